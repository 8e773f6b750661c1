"""Parameter sweeps of an experiment on Dask distributed.

>>> from cosim.sweep import run_sweep
>>> df = run_sweep("experiments/sweep_delay_eta.yaml", out="runs/sweep")   # doctest: +SKIP

:func:`run_sweep` (also ``cosim.sweep(...)`` and ``cosim.sweep.sweep``) builds every point on the client
(each mistake a located DiagramError before anything runs), ships each one with
its FMUs as bytes to the workers of an embedded LocalCluster or of a running
scheduler, and returns one row per point: the swept values, the run seed,
status, wall time and the energy audit's headline figures. See
:mod:`cosim.sweep.points` for grids and random draws, :mod:`cosim.sweep.worker`
for what runs on a worker (and how the per-run timeout works).
"""

import sys
import types

from cosim.sweep.experiment import SWEEP_SCHEMA, read_experiment
from cosim.sweep.points import (
                                Point,
                                make_points,
                                parse_grid,
                                parse_grid_item,
                                parse_range_item,
                                parse_ranges,
                                run_seed,
)
from cosim.sweep.run import (
                                INTERRUPTED,
                                SweepError,
                                results_frame,
                                run_sweep,
                                run_tasks,
                                write_results,
)

#: The same function under the name the package is known by.
sweep = run_sweep


class _CallableModule(types.ModuleType):
    """``cosim.sweep(...)`` runs a sweep: the package is also its main function."""

    def __call__(self, *args, **kwargs):
        return run_sweep(*args, **kwargs)


sys.modules[__name__].__class__ = _CallableModule

__all__ = [
                                "INTERRUPTED",
                                "SWEEP_SCHEMA",
                                "Point",
                                "SweepError",
                                "make_points",
                                "parse_grid",
                                "parse_grid_item",
                                "parse_range_item",
                                "parse_ranges",
                                "read_experiment",
                                "results_frame",
                                "run_seed",
                                "run_sweep",
                                "run_tasks",
                                "sweep",
                                "write_results",
]
