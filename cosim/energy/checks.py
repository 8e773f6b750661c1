"""Group check kinds: what a name in ``audit.groups.<group>.checks`` computes.

A check kind is a function of a group's series (:class:`GroupSeries`),
registered under the name a diagram uses::

    @register_check("passivity")
    def passivity(series: GroupSeries) -> dict:
        ...

Registering is all it takes: :func:`cosim.energy.spec.build_spec` accepts the
name (an unknown one is a located error with a did-you-mean over the registered
names), and :func:`cosim.energy.audit.audit` calls the function for every group
that names it. What it returns is ``audit.json``'s
``groups.<group>.checks.<name>``; it holds at least the keys of
:data:`RESULT_KEYS`, which the summary, the report and the sweep rows read.

Two kinds are registered here:

* ``passivity`` (the default): the group never gives back more than it held
  at the start, S(t) >= -H(0) at every sample;
* ``lossless``: the group gives back all it took, S(t) = H(t) - H(0) at every
  sample, within :data:`LOSSLESS_TOLERANCE` of its energy scale.

S is the weighted supply delivered into the group through its boundary ports
and H its weighted storage, both in J.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from cosim.energy.evidence import NOT_FINITE, PASSED, closed_group_blind, status_of
from cosim.errors import choices, did_you_mean
from cosim.plugins import Registry

#: Keys every check's result has: ``passed`` (bool); ``margin_J``, the smallest over
#: time of how far the group is from failing [J] (negative, beyond round-off, when it
#: failed) and ``t_min_s``, when [s]; ``violations``, the runs of samples where it
#: failed, [[t0, t1], ...] [s]. A kind may add ``blind``, why its figure says nothing
#: for this group; the result then has ``status`` ``unverified`` (else ``passed`` or
#: ``failed``) and ``passed`` False.
RESULT_KEYS = frozenset({"passed", "margin_J", "t_min_s", "violations"})

#: The checks of a group whose ``checks`` are not given.
DEFAULT_CHECKS = ("passivity",)

#: A passivity check fails when S + H(0) goes below -PASSIVITY_TOLERANCE x (energy
#: scale): round-off only.
PASSIVITY_TOLERANCE = 1e-9

#: A lossless check fails when |S - (H - H(0))| exceeds LOSSLESS_TOLERANCE x (energy
#: scale): the sampled coupling of the group's bonds creates or destroys energy at
#: first order in the step, as the coupling and balance checks allow (1 %).
LOSSLESS_TOLERANCE = 0.01


@dataclass(frozen=True)
class GroupSeries:
    """What a group check reads: the group's energy flows at every sample.

    Attributes
    ----------
    times : ndarray
        Sample times [s].
    supply : ndarray
        Weighted energy delivered into the group through its boundary ports since
        the start, as the neighbours delivered it [J].
    sampled_supply : ndarray
        The same, as the group's own ports metered it [J].
    storage : ndarray
        Weighted storage of the group, H(t) [J].
    through : float
        Weighted energy through the boundary ports, sum of |weight| x integral
        of |power| [J].
    boundary : tuple of str
        The boundary ports (none: a closed group).
    event_work : ndarray or None
        Work the timed events did on the group's blocks since the start [J],
        included in ``supply`` and ``sampled_supply``.
    name : str
        The group's name, for messages.
    """

    times: np.ndarray
    supply: np.ndarray
    sampled_supply: np.ndarray
    storage: np.ndarray
    through: float
    boundary: tuple = ()
    event_work: np.ndarray | None = None
    name: str = "group"

    @property
    def initial_storage(self) -> float:
        """H(0) [J]."""
        return float(self.storage[0])


@dataclass(frozen=True)
class GroupCheck:
    """A registered check kind: its name and the function that judges a group."""

    name: str
    judge: Callable[[GroupSeries], dict]

    def __call__(self, series: GroupSeries) -> dict:
        """The check's result for one group (the keys of :data:`RESULT_KEYS` and more).

        Raises
        ------
        TypeError
            If the kind's function left out a key of :data:`RESULT_KEYS`.
        """
        result = self.judge(series)
        missing = RESULT_KEYS - set(result)
        if missing:
            raise TypeError(f"group check '{self.name}' returned no {sorted(missing)}")
        if not np.isfinite(result["margin_J"]):
            result["blind"] = result.get("blind") or NOT_FINITE
        result.setdefault("status", status_of(result["passed"], result.get("blind"),
                                              result["margin_J"]))
        result["passed"] = result["status"] == PASSED
        return result


#: Registered check kinds by name: a plugin Registry like the other extension points, so
#: that a check kind a plugin registers is known wherever a check is looked up first.
GROUP_CHECKS: Registry[GroupCheck] = Registry("group check")
#: The GroupCheck made for each (name, judge): registering a judge again is harmless.
_MADE: dict[tuple, GroupCheck] = {}


def register_check(name: str) -> Callable:
    """Decorator: register ``judge(series: GroupSeries) -> dict`` as the check ``name``.

    Raises
    ------
    ValueError
        If another function is registered under ``name`` already.
    """
    def register(judge: Callable[[GroupSeries], dict]) -> Callable[[GroupSeries], dict]:
        GROUP_CHECKS.register(name, _MADE.setdefault((name, judge), GroupCheck(name, judge)))
        return judge
    return register


def unknown_check_hint(name: str) -> str:
    """A did-you-mean for an unregistered check name, else the registered names."""
    return did_you_mean(name, GROUP_CHECKS) or f"registered checks: {choices(GROUP_CHECKS)}"


def intervals(times: np.ndarray, bad: np.ndarray) -> list:
    """[[t_begin, t_end], ...] [s] of the runs of samples where ``bad`` holds."""
    if not bad.any():
        return []
    edges = np.diff(np.concatenate([[0], bad.astype(int), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    return [[float(times[a]), float(times[b])] for a, b in zip(starts, ends)]


@register_check("passivity")
def passivity(series: GroupSeries) -> dict:
    """Energetic passivity at the boundary: S(t) + H(0) >= 0 at every sample.

    Returns
    -------
    dict
        ``passed``; ``margin_J``, the minimum over time of S + H(0) [J], and
        ``t_min_s`` [s], when it happened; ``violations``, every interval where
        it was below -PASSIVITY_TOLERANCE x max(|H(0)|, max |S|); and
        ``sampled_margin_J``, the same minimum on the group's own sampled ports [J].
    """
    storage0 = series.initial_storage
    margin = series.supply + storage0
    scale = max(abs(storage0), float(np.max(np.abs(series.supply))), 1e-300)
    bad = margin < -PASSIVITY_TOLERANCE * scale
    k = int(np.argmin(margin))
    return {"passed": not bool(bad.any()), "margin_J": float(margin[k]),
            "t_min_s": float(series.times[k]), "violations": intervals(series.times, bad),
            "sampled_margin_J": float(np.min(series.sampled_supply + storage0)),
            "blind": None if series.boundary else closed_group_blind(series.name)}


@register_check("lossless")
def lossless(series: GroupSeries) -> dict:
    """Energy conserved: what entered the group is stored, S(t) = H(t) - H(0).

    The residual S - (H - H(0)) is the energy the group dissipated (> 0) or
    created (< 0); the check passes while its magnitude stays within
    LOSSLESS_TOLERANCE x the energy scale, the largest of the energy through the
    boundary, max |S| and max |H|.

    Returns
    -------
    dict
        ``passed``; ``margin_J``, the smallest allowance left over time,
        tolerance x scale - |residual| [J], and ``t_min_s`` [s], when it happened;
        ``residual_J``, the residual then [J], and ``fraction``, that residual over
        the scale; ``violations``, every interval where the allowance was exceeded;
        ``sampled_margin_J``, the same margin on the group's own sampled ports [J];
        and ``tolerance``.
    """
    stored = series.storage - series.initial_storage
    residual = series.supply - stored
    scale = max(series.through, float(np.max(np.abs(series.supply))),
                float(np.max(np.abs(series.storage))), 1e-300)
    allowed = LOSSLESS_TOLERANCE * scale
    bad = np.abs(residual) > allowed
    k = int(np.argmax(np.abs(residual)))
    sampled = float(np.max(np.abs(series.sampled_supply - stored)))
    return {"passed": not bool(bad.any()), "margin_J": allowed - abs(float(residual[k])),
            "t_min_s": float(series.times[k]), "residual_J": float(residual[k]),
            "fraction": float(residual[k]) / scale,
            "violations": intervals(series.times, bad), "sampled_margin_J": allowed - sampled,
            "tolerance": LOSSLESS_TOLERANCE}
