"""twokpi's pytest plugin (twokpi/testing.py): what it hands twokpi-graph, and that
pytest loads it from its entry point."""

from __future__ import annotations

from importlib.metadata import entry_points

from twokpi.testing import set_items
from twokpi_bringup.graph import overrides_from


def test_overrides_become_the_set_items_twokpi_graph_takes():
    overrides = {"sim": {"initial_phi": [0.25, -0.15], "wait_for_controller": True,
                         "mass_scale": 1.2},
                 "pendulum_controller": {"law": "my_controller.law:QuickPendulumLaw"}}
    items = set_items(overrides)
    assert items == ["sim:initial_phi:=[0.25, -0.15]", "sim:wait_for_controller:=true",
                     "sim:mass_scale:=1.2",
                     "pendulum_controller:law:=my_controller.law:QuickPendulumLaw"]
    assert overrides_from(items) == {
        "sim": ["-p", "initial_phi:=[0.25, -0.15]", "-p", "wait_for_controller:=true",
                "-p", "mass_scale:=1.2"],
        "pendulum_controller": ["-p", "law:=my_controller.law:QuickPendulumLaw"]}


def test_pytest_finds_the_plugin_by_its_entry_point(pytestconfig):
    (plugin,) = [ep for ep in entry_points(group="pytest11") if ep.value == "twokpi.testing"]
    assert pytestconfig.pluginmanager.get_plugin(plugin.name) is not None
    assert pytestconfig.pluginmanager.hasplugin(plugin.name)
