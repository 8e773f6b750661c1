"""Figures stated in prose, checked against the text that states them and rewritten.

A *stated figure* is a fragment of a document (experiments/README.md, an
experiment's YAML comments) that a function generates from runs, for example
``"empty at 8.27 s"``. The fragment is found in the document by its text with
every number a wildcard and every run of whitespace any whitespace (so that the
document may wrap it), and it must be found exactly once. Its numbers are then
compared one by one with the generated ones: a stated number is right when it is
within one unit of its last stated digit (``8.27`` within 0.01, ``263`` within 1,
``2.8e-09`` within 0.1e-09); the text between the numbers must be the same.
:func:`rewrite` puts the generated fragment in place of the stated one, keeping
the document's line breaks.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

#: A number as prose writes it: an optional sign (not after a digit: 6.76-9.98 is a
#: range), digits with an optional fraction, an optional exponent.
NUMBER = r"(?<![\w.])[-+]?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?(?![\w])"
_NUMBER = re.compile(NUMBER)


def _pattern(fragment: str) -> re.Pattern:
    """The regular expression that finds ``fragment`` with any numbers and wrapping."""
    out, at = [], 0
    for m in _NUMBER.finditer(fragment):
        out.append(_text_pattern(fragment[at:m.start()]))
        out.append(f"({NUMBER})")
        at = m.end()
    out.append(_text_pattern(fragment[at:]))
    return re.compile("".join(out))


def _text_pattern(text: str) -> str:
    # each run of whitespace matches any whitespace, and a comment marker after a line
    # break (a YAML comment wraps as "...\n  # ...")
    return r"\s+(?:#\s+)?".join(re.escape(part) for part in re.split(r"\s+", text))


def unit_of_last_digit(number: str) -> float:
    """One unit of the last digit ``number`` states (``"8.27"`` -> 0.01)."""
    mantissa, _, exponent = number.lower().partition("e")
    decimals = len(mantissa.partition(".")[2])
    return 10.0 ** (-decimals + (int(exponent) if exponent else 0))


@dataclass
class Mismatch:
    """What is wrong with one stated figure."""

    fragment: str          # what the runs generate
    problem: str           # why it does not match the document

    def __str__(self) -> str:
        return f"{self.problem}: expected {self.fragment!r}"


def locate(document: str, fragment: str) -> list[re.Match]:
    """Every place ``document`` states ``fragment`` (any numbers)."""
    return list(_pattern(fragment).finditer(document))


def check(document: str, fragment: str) -> Mismatch | None:
    """None when ``document`` states ``fragment`` once, each number within one unit of
    its last stated digit of the generated one; else what is wrong."""
    found = locate(document, fragment)
    if len(found) != 1:
        return Mismatch(fragment, "not stated" if not found else
                        f"stated {len(found)} times (give the fragment more context)")
    stated = found[0].groups()
    generated = _NUMBER.findall(fragment)
    off = [f"{s} (measured {g})" for s, g in zip(stated, generated)
           if abs(float(s) - float(g)) > unit_of_last_digit(s) * (1 + 1e-9)]
    if off:
        line = document.count("\n", 0, found[0].start()) + 1
        return Mismatch(fragment, f"line {line} states " + ", ".join(off))
    return None


def rewrite(document: str, fragment: str) -> str:
    """``document`` with its one statement of ``fragment`` given the generated numbers
    (its own whitespace kept)."""
    found = locate(document, fragment)
    if len(found) != 1:
        raise ValueError(str(Mismatch(fragment, "not stated" if not found else
                                      f"stated {len(found)} times")))
    m, generated = found[0], _NUMBER.findall(fragment)
    out, at = [], m.start()
    for k, number in enumerate(generated, start=1):
        out.append(document[at:m.start(k)])
        out.append(number)
        at = m.end(k)
    return document[:m.start()] + "".join(out) + document[at:m.end()] + document[m.end():]
