"""A diagram too large to compile runs on the Python loop, and says so."""

from __future__ import annotations

import numpy as np
import pytest

import cosim
from cosim.engine.engines import MAX_COMPILED_BLOCKS
from cosim.errors import DiagramError


def chain(n: int) -> str:
    """A sine through ``n`` Gain blocks in series, each k = 1 except the last (k = 2)."""
    lines = ["time: {start: 0, stop: 0.05, step: 0.001}", "blocks:", "  src: {type: Sine}"]
    lines += [f"  g{i}: {{type: Gain, parameters: {{k: {2.0 if i == n - 1 else 1.0}}}}}"
              for i in range(n)]
    lines += ["connections:", "  - {from: src.y, to: g0.u}"]
    lines += [f"  - {{from: g{i - 1}.y, to: g{i}.u}}" for i in range(1, n)]
    return "\n".join(lines) + "\n"


@pytest.mark.slow
def test_a_thousand_block_chain_runs_on_the_python_loop_with_the_reason():
    r = cosim.loads(chain(1000), name="chain.yaml").run()
    assert r.ok and r.engine == "python"
    assert f"more than the {MAX_COMPILED_BLOCKS} whose loop cosim compiles" in r.engine_note
    # every sample of the chain's end is twice the source, through 1000 feedthroughs
    np.testing.assert_array_equal(r["g999.y"], 2.0 * r["src.y"])


def test_insisting_on_the_compiled_loop_for_it_is_a_located_error():
    doc = chain(MAX_COMPILED_BLOCKS + 1).replace("blocks:", "engine: compiled\nblocks:", 1)
    with pytest.raises(DiagramError, match="engine: compiled is not possible"):
        cosim.loads(doc, name="chain.yaml").run()
