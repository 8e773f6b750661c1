"""The slave arm FMU swung into the wall FMU, bonded at the tip: a system of FMUs only,
with a power bond, for the SSP and OSP-IS tests."""

from __future__ import annotations

from ..conftest import ROOT


def arm_wall(stop: float) -> str:
    """The diagram's YAML text, running ``stop`` seconds at 0.5 ms, plain Jacobi."""
    return f"""
time: {{start: 0.0, stop: {stop}, step: 0.0005}}
algorithm: jacobi-plain
blocks:
  slave:
    use: {ROOT / "diagrams" / "robots" / "lee_li_slave.yaml"}
    parameters: {{q0_1: 0.3, q0_2: 1.2, qd0_1: 0.8, qd0_2: 0.0}}
  wall:
    use: {ROOT / "diagrams" / "environments" / "wall_fmu.yaml"}
bonds:
  - {{between: [wall.contact, slave.tip], name: contact}}
connections:
  - {{from: slave.p, to: wall.p}}
"""
