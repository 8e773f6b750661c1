"""Comparing unit strings: ``N.m`` equals ``N m`` equals ``m*N``; ``m/s`` equals ``m.s-1``.

Only the written form is normalised (base symbols and integer exponents); no
conversion factors are applied, so ``mm`` and ``m`` differ and a connection
between them is an error the user resolves with an explicit gain.
"""

from __future__ import annotations

import re
from collections import Counter

_TOKEN = re.compile(r"([A-Za-z_%]+)(\^?-?\d+)?")


def _factors(text: str, sign: int, into: Counter) -> None:
    for token in re.split(r"[\s.*·]+", text.strip()):
        if not token:
            continue
        m = _TOKEN.fullmatch(token)
        if not m:
            into[token] += sign
            continue
        exponent = int(m.group(2).lstrip("^")) if m.group(2) else 1
        into[m.group(1)] += sign * exponent


def normalize(unit: str | None) -> tuple:
    """A canonical form of a unit string; ``()`` for dimensionless or unspecified."""
    if not unit or unit.strip() in ("1", "-"):
        return ()
    counts: Counter = Counter()
    numerator, *denominators = unit.split("/")
    _factors(numerator, 1, counts)
    for d in denominators:
        _factors(d, -1, counts)
    counts.pop("1", None)
    return tuple(sorted((k, v) for k, v in counts.items() if v))


def compatible(a: str | None, b: str | None) -> bool:
    """Whether a connection from unit ``a`` to unit ``b`` needs no conversion.

    An unspecified unit on either side is accepted: many FMUs leave units out.
    """
    na, nb = normalize(a), normalize(b)
    return not na or not nb or na == nb
