"""Helpers of the report tests: run a diagram text, check a page, count its figures."""

from __future__ import annotations

import re

import cosim


def run_text(tmp_path_factory, name: str, text: str, **overrides):
    """(result, audit, run.json content) of the diagram ``text`` written as ``name.yaml``."""
    path = tmp_path_factory.mktemp("diagrams") / f"{name}.yaml"
    path.write_text(text)
    result = cosim.load(path, overrides=overrides or None).run()
    return result, result.audit(), result.run_info()


def assert_self_contained(page: str) -> None:
    """The page references nothing outside itself: images inline, no link, script or URL."""
    sources = re.findall(r'src="([^"]*)"', page)
    assert all(s.startswith("data:image/png;base64,") for s in sources), \
        [s[:40] for s in sources if not s.startswith("data:")]
    text = re.sub(r'data:image/png;base64,[A-Za-z0-9+/=]*', "data:", page)
    for needle in ("http", "<link", "<script", "url(", "@import", "src='"):
        assert needle not in text, needle


def images(page: str) -> int:
    """The number of figures of a page."""
    return len(re.findall(r"<img\b", page))
