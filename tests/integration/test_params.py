"""Node parameters over the real parameter services: described, ranged, read-only.

Each node runs in the test's process with the graph's parameters YAML; a second node
asks it through its /<node>/describe_parameters and /<node>/set_parameters services,
as `ros2 param describe` and `ros2 param set` do.
"""

from __future__ import annotations

import pytest
from rcl_interfaces.msg import ParameterType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from twokpi.nodes.derivator import DerivatorNode
from twokpi.nodes.joint_controller import JointControllerNode
from twokpi.nodes.param_schema import NODES
from twokpi.nodes.params import overrides_from_yaml
from twokpi.nodes.pendulum_controller import PendulumControllerNode
from twokpi.nodes.planner import PlannerNode
from twokpi.nodes.runner import ConfigError
from twokpi.nodes.sim import SimNode
from twokpi_bringup import params_file

pytestmark = pytest.mark.ros

CLASSES = {"sim": SimNode, "derivator": DerivatorNode,
           "pendulum_controller": PendulumControllerNode,
           "joint_controller": JointControllerNode, "planner": PlannerNode}
#: Declared by rclpy itself on every node.
RCLPY_OWN = {"use_sim_time", "start_type_description_service"}


def _make(context, name, **values):
    overrides = overrides_from_yaml(params_file(), name)
    overrides += [Parameter(k, value=v) for k, v in values.items()]
    return CLASSES[name](context=context, parameter_overrides=overrides)


def _call(executor, future):
    assert executor.spin_until(future.done), "no answer from the parameter service"
    return future.result()


@pytest.mark.parametrize("name", sorted(CLASSES))
def test_parameters_are_described_ranged_and_refuse_a_set(executor, name):
    node = executor.add(_make(executor.context, name))
    user = executor.add(Node("param_user", context=executor.context))
    client = AsyncParameterClient(user, name)
    assert executor.spin_until(client.services_are_ready)
    listed = _call(executor, client.list_parameters()).result.names
    schema = {spec.name: spec for spec in NODES[name]}
    assert set(listed) - RCLPY_OWN == set(schema)  # nothing declared outside the schema
    descriptors = _call(executor, client.describe_parameters(sorted(schema))).descriptors
    for d in descriptors:
        spec = schema[d.name]
        assert d.read_only and d.description == spec.description and d.type == spec.type.value
        if d.type == ParameterType.PARAMETER_DOUBLE:
            (r,) = d.floating_point_range
            assert (r.from_value, r.to_value) == spec.bounds
        assert not d.integer_range
        if spec.choices:
            assert all(c in d.additional_constraints for c in spec.choices)
    # `ros2 param set` of any of them is refused with the reason, and changes nothing.
    first = sorted(schema)[0]
    before = node.get_parameter(first).value
    response = _call(executor, client.set_parameters([Parameter(first, value=before)]))
    (result,) = response.results
    assert not result.successful and "read-only" in result.reason
    assert node.get_parameter(first).value == before


def test_setting_the_simulator_mass_scale_is_refused(executor):
    sim = executor.add(_make(executor.context, "sim", wait_for_controller=False))
    user = executor.add(Node("param_user", context=executor.context))
    client = AsyncParameterClient(user, "sim")
    assert executor.spin_until(client.services_are_ready)
    (result,) = _call(executor, client.set_parameters(
        [Parameter("mass_scale", value=2.0)])).results
    assert not result.successful
    assert result.reason == "Trying to set a read-only parameter: mass_scale."
    (value,) = _call(executor, client.get_parameters(["mass_scale"])).values
    assert value.double_value == 1.0 == sim.get_parameter("mass_scale").value


@pytest.mark.parametrize("name, values, message", [
    ("derivator", {"tau": 5.0},
     r"^parameter 'tau' of node 'derivator' is 5\.0, outside \[0\.0001, 1\] \(derivator time "
     r"constant \(s\)\)$"),
    ("derivator", {"tau": 1}, r"parameter 'tau' of node 'derivator': .* 1\.0, not 1\)$"),
    ("joint_controller", {"velocity_loop": "pid"},
     r"^parameter 'velocity_loop' of node 'joint_controller': unknown velocity loop 'pid': "
     r"choose one of paper, robust"),
    ("pendulum_controller", {"law": "twokpi.core.joint_control:JointVelocityController"},
     r"^parameter 'law' of node 'pendulum_controller': pendulum law '.*' \(twokpi\.core\."
     r"joint_control\.JointVelocityController\) has no method update"),
    ("sim", {"mode": "fast"}, r"'mode' of node 'sim' is 'fast', not one of lockstep, realtime"),
    ("sim", {"initial_phi": [0.1]}, r"'initial_phi' of node 'sim' has 1 values, not 2"),
    ("sim", {"initial_phi": [0.1, 4.0]}, r"'initial_phi' of node 'sim' is \[0\.1, 4\.0\]"),
    ("sim", {"physics_dt": 0.003}, r"'physics_dt' of node 'sim' is 0.003: it must divide"),
    ("sim", {"tf_period": 0.0405}, r"'tf_period' of node 'sim' is 0.0405 s, not a multiple"),
    ("pendulum_controller", {"control_period": 0.010},
     r"'control_period' of node 'pendulum_controller' is 0.01 s, not a multiple of the "
     r"robot's measurement period 0.004 s"),
    ("joint_controller", {"control_period": 0.002}, r"'control_period' .* not a multiple"),
    ("sim", {"control_period": 0.014}, r"'control_period' of node 'sim' .* not a multiple"),
    ("planner", {"default_start_delay": 0.05}, r"default_start_delay must lie within"),
])
def test_a_bad_value_stops_the_node_at_start_up_with_the_reason(ros_context, name, values,
                                                                  message):
    with pytest.raises(ConfigError, match=message):
        _make(ros_context, name, **values)


def test_a_missing_parameter_names_the_override_to_give(ros_context):
    with pytest.raises(ConfigError, match=r"'tau' of node 'derivator' is not set .*"
                                          r"give -p tau:=\.\.\.\)$"):
        DerivatorNode(context=ros_context)
