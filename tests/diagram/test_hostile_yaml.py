"""YAML that would exhaust the machine, or flood the terminal, is a located error."""

from __future__ import annotations

import subprocess
import sys

import pytest

import cosim
from cosim.diagram.located import MAX_VALUES
from cosim.errors import DiagramError


def alias_bomb(levels: int, fan: int = 9) -> str:
    lines = ["a0: &a0 [x, x, x, x, x, x, x, x, x]"]
    for k in range(1, levels + 1):
        lines.append(f"a{k}: &a{k} [" + ", ".join([f"*a{k - 1}"] * fan) + "]")
    return "\n".join(lines) + f"\ntime: {{stop: 1, step: 0.1}}\nblocks: {{s: {{type: Sine}}}}\n" \
        f"bomb: *a{levels}\n"


@pytest.mark.slow
def test_an_alias_bomb_stops_at_the_value_limit_with_its_location():
    with pytest.raises(DiagramError) as err:
        cosim.loads(alias_bomb(6), name="bomb.yaml")  # 9**7 = 4.8 million values
    problem = err.value.problems[0]
    assert f"more than {MAX_VALUES:,} values" in problem.message
    # a0..a5 hold 597,870 values; a6 (line 7) is the key that passes the limit
    assert problem.path == ("a6",)
    assert (problem.location.file, problem.location.line) == ("bomb.yaml", 7)
    assert len(str(err.value)) < 600


@pytest.mark.slow
def test_a_nine_level_bomb_fails_fast_under_a_memory_limit(tmp_path):
    """9**10 values if expanded: the child, held to 2 GB, reports it and exits 2."""
    path = tmp_path / "bomb.yaml"
    path.write_text(alias_bomb(9))
    script = ("import resource, sys; "
              "resource.setrlimit(resource.RLIMIT_AS, (2 << 30, 2 << 30)); "
              "from cosim.cli import main; sys.exit(main(['validate', sys.argv[1]]))")
    child = subprocess.run([sys.executable, "-c", script, str(path)], capture_output=True,
                           text=True, timeout=600)
    assert child.returncode == 2, child.stderr[-2000:]
    assert "values (YAML aliases" in child.stderr and f"{path}:" in child.stderr


def test_a_huge_wrong_value_is_quoted_cut_short():
    items = ", ".join(str(i) for i in range(2000))
    with pytest.raises(DiagramError) as err:
        cosim.loads(f"time: {{stop: [{items}], step: 0.1}}\nblocks: {{s: {{type: Sine}}}}\n")
    text = str(err.value)
    assert "characters)" in text and len(text) < 600
