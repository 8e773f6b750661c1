"""What of a diagram fixes its plan: everything but parameter values and event values.

Two points of a sweep that differ only in ``blocks.NAME.parameters.*`` values and
in the ``value`` or ``at`` of events have the same *structure*: the same blocks,
signals, connections, bonds, recording and time grid. A plan made for one can be
renewed for the other (:meth:`cosim.engine.plan.Plan.renew`) instead of built
again. Whether a parameter value changes a block's shape (a delay line's length
sets its state size) is not visible here; the plan checks that when it renews.
"""

from __future__ import annotations

import json
from typing import Any

#: Stands for a value that does not belong to the structure.
_MASKED = "<value>"


def structure_key(diagram) -> str:
    """A text equal for two diagrams exactly when their structure is equal.

    Parameters
    ----------
    diagram : Diagram
        A loaded diagram (its ``doc`` is resolved: includes, uses, overrides).

    Returns
    -------
    str
        The document as canonical JSON with every block parameter value and every
        event ``value`` and ``at`` masked (parameter names stay: a parameter given
        or left at its default is a difference).
    """
    data = diagram.doc.data
    if not isinstance(data, dict):
        return json.dumps(data, sort_keys=True, default=str)
    masked: dict[str, Any] = dict(data)
    blocks = data.get("blocks")
    if isinstance(blocks, dict):
        masked["blocks"] = {name: _without_values(spec) for name, spec in blocks.items()}
    events = data.get("events")
    if isinstance(events, list):
        masked["events"] = [{k: (_MASKED if k in ("value", "at") else v)
                             for k, v in e.items()} if isinstance(e, dict) else e
                            for e in events]
    return json.dumps(masked, sort_keys=True, default=str)


def _without_values(spec: Any) -> Any:
    if not isinstance(spec, dict) or not isinstance(spec.get("parameters"), dict):
        return spec
    return {**spec, "parameters": {name: _MASKED for name in spec["parameters"]}}
