"""The quickstart experiment gives one verdict whichever wall it is given."""

from __future__ import annotations

import pytest

import cosim
from tests.conftest import ROOT

EXPERIMENT = ROOT / "experiments" / "contact_delay_35ms.yaml"
WALL_FMU = ROOT / "diagrams" / "environments" / "wall_fmu.yaml"


@pytest.mark.slow
def test_the_wall_fmu_swapped_into_the_quickstart_run_fails_like_the_native_wall():
    """Issue 26 case 1: the wall FMU used to turn the contact bond's FAIL into a PASS
    (the wall metered, the figure only the slave's trapezoid error, -2.9e-6 J)."""
    audits = {}
    for name, overrides in (("native", {}), ("fmu", {"blocks.wall.use": str(WALL_FMU)})):
        result = cosim.load(EXPERIMENT, overrides).run(engine="python")
        assert result.status == "ok", result.error
        audits[name] = result.audit()
    native, fmu = (audits[n]["bonds"]["contact"]["checks"]["coupling"] for n in audits)
    assert fmu["evidence"]["impedance"]["view"] == native["evidence"]["impedance"]["view"] \
        == "balance"
    assert fmu["status"] == native["status"] == "failed"
    assert fmu["created_J"] == pytest.approx(native["created_J"], rel=1e-9)
    assert fmu["fraction_of_net"] == pytest.approx(0.0409, abs=5e-4)
    assert audits["fmu"]["summary"]["counts"] == audits["native"]["summary"]["counts"]
