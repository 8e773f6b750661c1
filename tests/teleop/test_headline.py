"""The sweep headline figures of a LeeLiController block (registered by cosim.teleop.plugin)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import cosim
from cosim.sweep.headline import headline
from cosim.sweep.report import sweep_html

ROOT = Path(__file__).resolve().parents[2]
CONTACT = ROOT / "diagrams" / "teleop" / "lee_li_contact.yaml"


@pytest.mark.slow
def test_a_controllers_row_has_its_coordination_error_and_flywheel_times():
    result = cosim.load(CONTACT, {"time.stop": 1.0}).run()
    row = headline(result)
    assert list(row)[-3:] == ["qE_max_deg", "locked_empty_s", "shape_empty_s"]
    qE = np.column_stack([result["controller.qE[0]"], result["controller.qE[1]"]])
    assert row["qE_max_deg"] == float(np.degrees(np.max(np.abs(qE))))
    assert math.isnan(row["locked_empty_s"]) and math.isnan(row["shape_empty_s"])  # full
    frame = pd.DataFrame([{"point": 0, "status": "ok", "x": 1.0, **row, "wall_time_s": 1.0}])
    page = sweep_html(frame, ["x"], {"experiment": "e.yaml", "seed": 1})
    assert "<figcaption>max |coordination error qE| (qE_max_deg)</figcaption>" in page
    assert ('<p class="note">never: the flywheel never emptied; n/a: the run did not '
            "finish (its status says why).</p>") in page
    assert page.count("<td class=\"num\">never</td>") == 2
