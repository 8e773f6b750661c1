"""The verdict of the paper comparison: a figure against what the paper says of it."""

from __future__ import annotations

from cosim.teleop.paper_comparison import AGREEMENT, our_onset, verdict


def test_a_number_agrees_within_the_stated_share_and_differs_beyond():
    assert verdict("force_ratio", 6.1 * (1 + 0.9 * AGREEMENT), 6.1) == "agrees"
    assert verdict("force_ratio", 6.1 * (1 + 1.1 * AGREEMENT), 6.1) == "differs"
    assert verdict("qE_max_deg", [0.4, 0.6], 0.5) == "agrees"
    assert verdict("qE_max_deg", [0.4, 0.7], 0.5) == "differs"      # every link must


def test_an_inequality_holds_on_every_link():
    assert verdict("qE_final_deg", [6.8, 3.6], ">= 2") == "agrees"
    assert verdict("qE_final_deg", [6.8, 1.9], ">= 2") == "differs"
    assert verdict("qE_max_deg", [0.1, 0.3], "< 0.5") == "agrees"


def test_texts_and_silence_are_not_compared_and_never_is_checked():
    assert verdict("unstable_s", [[1.0, 2.0]], "from the delay on") == "not compared"
    assert verdict("force_ratio", 5.5, None) == "not compared"
    assert verdict("shape_empty_s", None, "never") == "agrees"
    assert verdict("p_off_s", [], "never") == "agrees"
    assert verdict("p_off_s", [[3.0, 4.0]], "never") == "differs"
    assert verdict("shape_empty_s", None, 30.0) == "differs"          # claimed, never here


def test_times_are_compared_since_each_onset():
    # the paper's delay at 4 s and its event at 30 s (26 s later); ours 5.5 s and 27 s
    assert verdict("p_final_off_s", 27.0, 30.0) == "agrees"
    assert verdict("locked_empty_s", 8.3, 6.5) == "differs"          # 28 % late in run time
    assert verdict("locked_empty_s", 8.3, 6.5, onsets=(5.5, 4.0)) == "agrees"   # 2.8 vs 2.5 s
    assert verdict("locked_empty_s", 9.5, 6.5, onsets=(5.5, 4.0)) == "differs"  # 4.0 vs 2.5 s
    # intervals compare by their first start
    assert verdict("unstable_s", [[6.0, 9.0], [10.0, 11.0]], 4.5, onsets=(5.5, 4.0)) == "agrees"


def test_our_onset_is_the_first_event_on_the_named_block():
    run = {"events": [{"block": "controller", "time_s": 1.0},
                      {"block": "sensing_delay", "time_s": 5.5},
                      {"block": "sensing_delay", "time_s": 9.0}]}
    assert our_onset({"onset": {"paper_s": 4.0, "block": "sensing_delay"}}, run) == 5.5
    assert our_onset({"onset": {"paper_s": 4.0, "block": "wall"}}, run) is None
    assert our_onset({}, run) is None and our_onset(None, None) is None
