"""Plugins found through entry points, loaded once on first need, a broken one reported."""

from __future__ import annotations

import threading
import time
from importlib.metadata import EntryPoint

import pytest

from cosim.blocks.registry import BLOCK_TYPES, block_type
from cosim.errors import UnknownBlockType
from cosim.plugins import GROUP, Plugins, Registry

HERE = __name__

#: The registry the fake plugins of these tests fill; set by each test.
WIDGETS: Registry | None = None
CALLS: list[str] = []


def register_widgets() -> None:
    """A plugin: registers two widgets, one of them looked up while registering."""
    CALLS.append("widgets")
    WIDGETS.register("knob", "a knob")
    assert "no such widget" not in WIDGETS       # a lookup while loading: no recursion
    WIDGETS.register("dial", "a dial")


def register_slowly() -> None:
    CALLS.append("slow")
    time.sleep(0.2)
    WIDGETS.register("late", "registered after 0.2 s")


def raise_while_registering() -> None:
    raise RuntimeError("the plugin is broken")


def point(name: str, function: str) -> EntryPoint:
    return EntryPoint(name, f"{HERE}:{function}", GROUP)


@pytest.fixture
def widgets(monkeypatch):
    """A registry whose plugins are a working one, a missing module and a raising one."""
    declared = [point("widgets", "register_widgets"),
                EntryPoint("gone", "cosim_no_such_application.plugin:register", GROUP),
                point("broken", "raise_while_registering")]
    registry = Registry("widget", Plugins(GROUP, lambda group: declared))
    monkeypatch.setattr(__import__(HERE, fromlist=["x"]), "WIDGETS", registry)
    CALLS.clear()
    return registry


def test_an_unknown_key_loads_the_plugins_once(widgets):
    widgets.register("builtin", "a builtin widget")    # registering loads nothing
    assert CALLS == [] and widgets["builtin"] == "a builtin widget" and CALLS == []
    assert widgets["knob"] == "a knob" and CALLS == ["widgets"]
    assert widgets.get("nothing") is None and "nothing" not in widgets
    assert sorted(widgets) == ["builtin", "dial", "knob"] and len(widgets) == 3
    assert CALLS == ["widgets"]                        # once, whatever is asked after
    assert widgets.plugins.loaded == ["widgets"]


def test_listing_loads_the_plugins(widgets):
    assert list(widgets.items()) == [("knob", "a knob"), ("dial", "a dial")]


def test_a_plugin_that_fails_is_named_with_its_error_and_the_others_still_load(widgets):
    assert widgets["dial"] == "a dial"
    failed = widgets.plugins.failed
    assert list(failed) == ["gone (cosim_no_such_application.plugin:register)",
                            f"broken ({HERE}:raise_while_registering)"]
    assert failed[f"broken ({HERE}:raise_while_registering)"] == \
        "RuntimeError: the plugin is broken"
    assert failed["gone (cosim_no_such_application.plugin:register)"].startswith(
        "ModuleNotFoundError: No module named 'cosim_no_such_application'")
    note = widgets.plugins.failure_note()
    assert note.startswith("plugin gone (cosim_no_such_application.plugin:register) failed "
                           "to load: ModuleNotFoundError") and "plugin broken" in note


def test_a_key_registered_twice_with_another_value_is_refused(widgets):
    value = object()
    assert widgets.register("wheel", value) is value
    assert widgets.register("wheel", value) is value   # the same again: harmless
    with pytest.raises(ValueError, match="widget 'wheel' is registered twice"):
        widgets.register("wheel", object())


def test_a_thread_asking_while_another_loads_waits_for_it(monkeypatch):
    registry = Registry("widget", Plugins(GROUP, lambda group: [point("slow", "register_slowly")]))
    monkeypatch.setattr(__import__(HERE, fromlist=["x"]), "WIDGETS", registry)
    CALLS.clear()
    seen = {}

    def ask(name):
        seen[name] = registry.get("late")

    threads = [threading.Thread(target=ask, args=(n,)) for n in ("a", "b", "c")]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert seen == dict.fromkeys("abc", "registered after 0.2 s") and CALLS == ["slow"]


def test_the_unknown_block_type_error_names_the_plugins_that_failed(monkeypatch):
    declared = [EntryPoint("gone", "cosim_no_such_application.plugin:register", GROUP)]
    monkeypatch.setattr(BLOCK_TYPES, "plugins", Plugins(GROUP, lambda group: declared))
    with pytest.raises(UnknownBlockType) as caught:
        block_type("NoSuchController")
    message = str(caught.value)
    assert message.startswith("unknown block type 'NoSuchController'; plugin gone "
                              "(cosim_no_such_application.plugin:register) failed to load: "
                              "ModuleNotFoundError: No module named 'cosim_no_such_application'")


def register_a_check() -> None:
    """A plugin: registers a group check kind."""
    from cosim.energy.checks import register_check
    register_check("plugin_check")(lambda series: {"passed": True, "margin_J": 0.0,
                                                   "t_min_s": 0.0, "violations": []})


def test_a_check_kind_a_plugin_registers_is_known_where_checks_are_looked_up(monkeypatch):
    """GROUP_CHECKS is a Registry: asking it for a kind it lacks loads the plugins, as
    the block-type registry does (a plain dict knew a plugin's kind only if another
    registry had happened to load the plugins first)."""
    from cosim.energy.checks import GROUP_CHECKS
    declared = [point("checks", "register_a_check")]
    monkeypatch.setattr(GROUP_CHECKS, "plugins", Plugins(GROUP, lambda group: declared))
    try:
        assert "plugin_check" in GROUP_CHECKS
        assert GROUP_CHECKS["plugin_check"].name == "plugin_check"
    finally:
        GROUP_CHECKS.pop("plugin_check", None)
