"""Where a block's view sits in the plan's arrays."""

from __future__ import annotations

import numpy as np


def offset_in(view: np.ndarray, base: np.ndarray) -> int:
    """Index in ``base`` of the first element of ``view``, a float64 view into it."""
    if view.size == 0:
        return 0
    return (view.__array_interface__["data"][0] - base.__array_interface__["data"][0]) // 8
