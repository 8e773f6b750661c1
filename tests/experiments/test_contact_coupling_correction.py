"""The delayed contact of Fig. 7 with the slave-wall bond corrected (``coupling:``).

Under zoh the wall force the slave holds for 0.5 ms creates 4 % of the bond's net
transfer, and that energy feeds the delay's instability. A correction removes it;
the paper's claims still hold, with a smaller force swing, nearer the converged
20 kHz run (16.4 N, experiments/README.md).
"""

from __future__ import annotations

import numpy as np
import pytest

import cosim
from cosim.teleop import measure

from ..conftest import ROOT

NAME = "contact_delay_35ms"


def run(method: str | None):
    overrides = {} if method is None else {"coupling": {"bonds": {"contact": {
        "method": method, "max_damping": 1000.0}}}}
    return cosim.load(ROOT / "experiments" / f"{NAME}.yaml", overrides).run()


@pytest.fixture(scope="module")
def zoh():
    return run(None)


@pytest.mark.slow
@pytest.mark.parametrize("method", ["nepce", "passivity"])
def test_the_corrected_contact_feels_the_walls_damping_and_keeps_the_papers_claims(
        zoh, method):
    corrected = run(method)
    bond = corrected.audit()["bonds"]["contact"]
    assert abs(bond["residual_J"]) < 1e-3 * bond["net_J"]        # the 0.1 %
    assert abs(bond["peak_created_J"]) < 5e-3 * bond["net_J"]
    assert bond["correction"]["saturated_fraction"] == 0.0
    plain = zoh.audit()["bonds"]["contact"]
    assert plain["residual_J"] > 0.03 * plain["net_J"]          # what zoh created
    # It removed what zoh would have created on this trajectory (some 4 % of the net).
    assert -bond["correction"]["correction_J"] == pytest.approx(
        bond["correction"]["uncorrected_J"], rel=0.01)
    assert -bond["correction"]["correction_J"] > 0.03 * bond["net_J"]
    before = measure.contact_figures(zoh, delay_at=measure.DELAY_AT[NAME],
                                     release=measure.RELEASE[NAME])
    after = measure.contact_figures(corrected, delay_at=measure.DELAY_AT[NAME],
                                    release=measure.RELEASE[NAME])
    # The paper's claims: unstable with the delay, stable again once the locked flywheel
    # is empty, passive throughout.
    assert after.passed and after.drained_s is not None
    assert after.spread_after_N > 10 * after.spread_before_N + 5.0
    assert after.spread_end_N < 0.2 * after.spread_after_N
    # What the created energy did: it fed the swing, and it drained the flywheel sooner.
    assert after.spread_after_N < 0.6 * before.spread_after_N
    assert after.drained_s > before.drained_s
    assert np.isfinite(corrected["contact_coupling.damping"]).all()
