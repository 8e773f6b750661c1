"""The sweep headline figures of a ``LeeLiController`` block.

``qE_max_deg`` (max |qE| over both joints over the whole run [deg]),
``locked_empty_s`` and ``shape_empty_s`` (the first time E_locked, E_shape fall
below :data:`EMPTY_J` [s]; NaN if never). Each is NaN when its signals were not
recorded. The teleop plugin registers them (:mod:`cosim.teleop.plugin`).
"""

from __future__ import annotations

import math

import numpy as np

from cosim.sweep.headline import BlockHeadlines, HeadlineFigure
from cosim.teleop.paper_figures import first_below

#: A flywheel counts as empty below this energy [J].
EMPTY_J = 1e-3

_EMPTIED = "the flywheel never emptied"

#: The figures, in column order.
FIGURES = (
    HeadlineFigure("qE_max_deg", "deg", "max |coordination error qE|"),
    HeadlineFigure("locked_empty_s", "s", "time the locked flywheel empties (< 1e-3 J)",
                   never=_EMPTIED),
    HeadlineFigure("shape_empty_s", "s", "time the shape flywheel empties (< 1e-3 J)",
                   never=_EMPTIED),
)


def controller_headline(controller: str, result) -> dict:
    """The :data:`FIGURES` of one controller block of a finished run (a ``Result``)."""
    qe = [c for c in result.columns if c == f"{controller}.qE" or c.startswith(f"{controller}.qE[")]
    row = {"qE_max_deg": (float(np.degrees(max(np.max(np.abs(result[c])) for c in qe)))
                          if qe and result.data.shape[0] else math.nan)}
    for key, signal in (("locked_empty_s", "E_locked"), ("shape_empty_s", "E_shape")):
        column = f"{controller}.{signal}"
        emptied = (first_below(result.times, result[column], EMPTY_J)
                   if column in result.columns else None)
        row[key] = math.nan if emptied is None else emptied
    return row


#: What a sweep's row of a run with a LeeLiController block carries of it.
CONTROLLER_HEADLINES = BlockHeadlines(FIGURES, controller_headline)
