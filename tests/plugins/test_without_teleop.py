"""The generic library does not need the teleop application: delete it and the rest works.

One test copies the ``cosim`` package without ``cosim/teleop/`` and runs, in a
fresh interpreter that sees only that copy (its entry points still declaring the
teleop plugin), a non-teleop example: load, run, audit, report, sweep row; and
the error for ``type: LeeLiController`` names the plugin that failed to load.
The other reads the sources: no module outside ``cosim/teleop/`` imports the
application or names its block type.
"""

from __future__ import annotations

import ast
import json
import os
import shutil
import site
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from cosim.plugins import GROUP

from ..conftest import ROOT

PACKAGE = ROOT / "cosim"
APPLICATION = PACKAGE / "teleop"

#: What the fresh interpreter runs: argv = the copy's directory, the output directory,
#: the example diagram, then the directories of the installed dependencies.
CHILD = r"""
import importlib.util, json, sys
copy, out, example, *dependencies = sys.argv[1:]
sys.path[:0] = [copy, *dependencies]

import cosim
from cosim.errors import DiagramError
from cosim.plugins import PLUGINS
from cosim.report import summary_text, write_reports
from cosim.sweep.headline import headline

facts = {"cosim": cosim.__file__, "teleop": importlib.util.find_spec("cosim.teleop") is None}
result = cosim.load(example).run()
audit = result.audit()
paths = write_reports(out, audit, result.df, result.run_info())
facts["reports"] = [str(p) for p in paths]
facts["summary"] = summary_text(audit, result.run_info())
facts["headline"] = sorted(headline(result))
try:
    cosim.loads("time: {stop: 0.01, step: 0.001}\n"
                "blocks: {controller: {type: LeeLiController}}\n").plan()
except DiagramError as error:   # the plan reports every problem, located
    facts["unknown"] = str(error)
facts["failed"] = PLUGINS.failed
print(json.dumps(facts))
"""


def _install_copy(target: Path) -> Path:
    """A checkout without the application: ``cosim`` minus ``cosim/teleop``, ``fmus``, and
    the checkout's metadata (name, version, entry points) as an installed distribution
    beside them; returns the directory."""
    shutil.copytree(PACKAGE, target / "cosim",
                    ignore=lambda folder, names: [n for n in names if n == "__pycache__"
                                                  or Path(folder, n) == APPLICATION])
    (target / "fmus").symlink_to(ROOT / "fmus")      # the FMU sources, built beside the package
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    info = target / f"cosim-{project['version']}.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {project['name']}\n"
                                   f"Version: {project['version']}\n")
    groups = project.get("entry-points", {})
    (info / "entry_points.txt").write_text("".join(
        f"[{group}]\n" + "".join(f"{name} = {value}\n" for name, value in points.items())
        for group, points in groups.items()))
    return target


@pytest.mark.slow
def test_the_generic_library_works_with_the_teleop_application_deleted(tmp_path):
    declared = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["entry-points"]
    assert declared[GROUP]["teleop"] == "cosim.teleop.plugin:register"
    copy = _install_copy(tmp_path / "site")
    assert (copy / "cosim" / "report").is_dir() and not (copy / "cosim" / "teleop").exists()
    # -S: no site-packages and no .pth file, so no editable install's finder serves the
    # checkout's cosim; the child puts the copy, then the dependencies, on its path.
    dependencies = [p for p in site.getsitepackages() + [site.getusersitepackages()]
                    if Path(p).is_dir()]
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    example = ROOT / "diagrams" / "examples" / "oscillator.yaml"
    done = subprocess.run([sys.executable, "-S", "-c", CHILD, str(copy), str(tmp_path / "out"),
                           str(example), *dependencies],
                          env=env, cwd=tmp_path, capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr[-3000:]
    facts = json.loads(done.stdout.strip().splitlines()[-1])
    assert facts["cosim"] == str(copy / "cosim" / "__init__.py") and facts["teleop"]
    md, page = (Path(p).read_text() for p in facts["reports"])
    assert md.startswith("# Energy report: oscillator") and "Paper comparison" not in md
    assert page.count("<img") == 3        # ports, bond residuals, recorded signals
    assert facts["summary"].splitlines()[-1] == "status: ok"
    assert facts["headline"] == ["coupling_passed:plant_coupling", "residual_J:plant_coupling"]
    failed = "plugin teleop (cosim.teleop.plugin:register) failed to load: " \
             "ModuleNotFoundError: No module named 'cosim.teleop'"
    assert f"blocks.controller.type: unknown block type 'LeeLiController'; {failed}" \
        in facts["unknown"]
    assert list(facts["failed"]) == ["teleop (cosim.teleop.plugin:register)"]


def _generic_modules() -> list[Path]:
    return sorted(p for p in PACKAGE.rglob("*.py") if APPLICATION not in p.parents)


def _imported(tree: ast.AST) -> list[str]:
    """Every module an ``import`` or ``from ... import`` names (``from cosim import x``:
    ``cosim.x``), and every string constant that looks like a module path."""
    names = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module:
            names += [node.module] + [f"{node.module}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Constant) and isinstance(node.value, str):
            names.append(node.value)
    return names


def test_no_generic_module_imports_the_application_or_names_its_block_type():
    assert _generic_modules(), PACKAGE
    offenders = []
    for path in _generic_modules():
        source = path.read_text()
        where = path.relative_to(ROOT)
        if any(n == "cosim.teleop" or n.startswith("cosim.teleop.")
               for n in _imported(ast.parse(source))):
            offenders.append(f"{where} imports cosim.teleop")
        if "LeeLiController" in source:
            offenders.append(f"{where} names LeeLiController")
    assert not offenders, offenders
