"""The parameter schema against the graph's parameters YAML: one place per value."""

from __future__ import annotations

import pytest
import yaml
from rcl_interfaces.msg import ParameterType
from twokpi.nodes.param_schema import DOUBLE, INTEGER, NODES, SHARED, STRING
from twokpi.nodes.params import descriptor
from twokpi_bringup import params_file

UNITS = ("s", "m", "rad", "rad/s²", "N·m", "N·m/rad", "N·m·s/rad", "bytes", "messages",
         "no unit")
YAML = yaml.safe_load(params_file().read_text())


def _section(name):
    return YAML.get(name, {}).get("ros__parameters", {})


def test_a_value_read_by_several_nodes_is_given_once_under_the_wildcard():
    # A name in several tables is either one shared spec or each node's own parameter
    # (stale_after: each controller's own watchdog), never a copy of a shared one.
    for node, specs in NODES.items():
        for spec in specs:
            if spec.name in SHARED:
                assert spec is SHARED[spec.name], (node, spec.name)
    assert all(sum(SHARED[name] in specs for specs in NODES.values()) > 1 for name in SHARED)
    assert set(_section("/**")) == set(SHARED) | {"use_sim_time"}
    for node in NODES:
        assert not set(_section(node)) & set(SHARED), node


def test_every_yaml_value_is_a_declared_parameter_and_every_declared_one_is_valued():
    for node, specs in NODES.items():
        names = {spec.name for spec in specs}
        given = set(_section(node)) - {"use_sim_time"}
        assert given <= names, (node, given - names)  # a typo would be ignored by rclpy
        if node != "recorder":  # started on its own: its values come from its options
            assert names - set(SHARED) == given, (node, names - given)


def test_every_spec_is_described_and_every_number_ranged():
    for node, specs in NODES.items():
        for spec in specs:
            assert spec.description and spec.read_only, (node, spec.name)
            if spec.type in (DOUBLE, INTEGER):
                low, high = spec.bounds
                assert low < high, (node, spec.name)
                assert any(f"({unit})" in spec.description for unit in UNITS), \
                    (node, spec.name)
            if spec.choices:
                assert spec.type is STRING


def test_descriptor_carries_the_range_and_the_choices():
    (tau,) = NODES["derivator"]
    d = descriptor(tau)
    assert d.type == ParameterType.PARAMETER_DOUBLE and d.read_only
    assert (d.floating_point_range[0].from_value, d.floating_point_range[0].to_value) == \
        tau.bounds
    chunk = next(s for s in NODES["recorder"] if s.name == "chunk_size")
    assert descriptor(chunk).integer_range[0].to_value == chunk.bounds[1]
    mode = next(s for s in NODES["joint_controller"] if s.name == "mode")
    assert descriptor(mode).additional_constraints == "one of: " + ", ".join(mode.choices)
    phi = next(s for s in NODES["sim"] if s.name == "initial_phi")
    assert not descriptor(phi).floating_point_range  # rcl ranges are for scalars
    assert "2 values" in descriptor(phi).additional_constraints


def test_the_graph_sets_a_shared_value_for_every_node_or_not_at_all():
    from twokpi_bringup.graph import Graph, overrides_from

    with pytest.raises(ValueError, match=r"one value for the whole graph; .*'\*:control_peri"):
        overrides_from(["joint_controller:control_period:=0.024"])
    graph = Graph(overrides=overrides_from(["*:control_period:=0.024",
                                            "sim:mass_scale:=1.2"]))
    for executable, node in graph.nodes():
        assert "control_period:=0.024" in graph.command(executable, node), node
    assert "mass_scale:=1.2" in graph.command("twokpi-sim", "sim")
    assert "mass_scale:=1.2" not in graph.command("twokpi-planner", "planner")
    recorder = Graph(record="r", overrides=overrides_from(["*:control_period:=0.024"]))
    assert "control_period:=0.024" not in recorder.command("twokpi-record", "recorder")
