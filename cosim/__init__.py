"""cosim: co-simulation of FMUs and block diagrams with an energy audit.

>>> import cosim
>>> result = cosim.load("diagrams/examples/oscillator.yaml").run()
>>> result.df.head()
"""

from cosim.numba_cache import place_numba_cache

place_numba_cache()  # before any cached kernel is defined

from cosim.block import Block, PowerPortDecl  # noqa: E402
from cosim.blocks import register_block  # noqa: E402
from cosim.diagram.model import Diagram  # noqa: E402
from cosim.errors import (  # noqa: E402
    BlockConfigError, CosimError, DiagramError, FmuError, SimulationError,
)
from cosim.pipeline import Result, Simulation, load, loads  # noqa: E402
from cosim.ports import PORT_KINDS, Parameter, PowerPort, Signal  # noqa: E402

__version__ = "0.1.0"


def __getattr__(name: str):
    # cosim.sweep(...) imports Dask only when a sweep is asked for.
    if name == "sweep":
        import importlib
        return importlib.import_module("cosim.sweep")
    raise AttributeError(f"module 'cosim' has no attribute {name!r}")

__all__ = [
    "Block", "BlockConfigError", "CosimError", "Diagram", "DiagramError", "FmuError",
    "PORT_KINDS", "Parameter", "PowerPort", "PowerPortDecl", "Result", "Signal", "Simulation",
    "SimulationError", "load", "loads", "register_block", "sweep",
]
