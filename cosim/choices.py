"""The names a diagram chooses among, written once: the schema, the command line, the
plan and the loops read them from here.

An algorithm couples the blocks within a base step (see *Concepts* in the README);
an engine is the loop that runs the plan; a coupling method is how a bond's sampled
coupling is corrected (``zoh``: none).
"""

from __future__ import annotations

#: Co-simulation algorithms: Gauss-Seidel, Jacobi, and Jacobi as libcosim steps it.
ALGORITHMS = ("gauss-seidel", "jacobi", "jacobi-plain")
#: Loops: ``auto`` compiles when every block can be compiled.
ENGINES = ("auto", "compiled", "python")
#: Bond coupling corrections, ``zoh`` (none) first: the others' index is their code in
#: the correction block's parameter vector.
COUPLING_METHODS = ("zoh", "nepce", "passivity")
