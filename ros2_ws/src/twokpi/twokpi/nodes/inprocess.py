"""The whole node graph in one process, on one executor (tests, benchmarks, tuning).

Same nodes, same parameters file and same topics as the multi-process graph; only the
transport is intra-process DDS. Here, under twokpi, so that twokpi's pytest plugin
(twokpi/testing.py) can start it without twokpi_bringup.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from rclpy.executors import SingleThreadedExecutor

from twokpi.nodes.derivator import DerivatorNode
from twokpi.nodes.joint_controller import JointControllerNode
from twokpi.nodes.params import overrides_from_yaml
from twokpi.nodes.pendulum_controller import PendulumControllerNode
from twokpi.nodes.planner import PlannerNode
from twokpi.nodes.runner import default_params_file
from twokpi.nodes.sim import SimNode

NODE_CLASSES = {
    "sim": SimNode,
    "derivator": DerivatorNode,
    "pendulum_controller": PendulumControllerNode,
    "joint_controller": JointControllerNode,
    "planner": PlannerNode,
}


@dataclass
class InProcessGraph:
    nodes: dict
    executor: SingleThreadedExecutor

    def close(self) -> None:
        for node in self.nodes.values():
            self.executor.remove_node(node)
            close = getattr(node, "close", None)
            if close:
                close()
            node.destroy_node()
        self.executor.shutdown()


def build_graph(context, params: Path | None = None, overrides: dict | None = None,
                executor=None) -> InProcessGraph:
    """Create every node in `context`; `overrides` maps node name → {param: value}."""
    from rclpy.parameter import Parameter

    params = params or Path(default_params_file())
    executor = executor or SingleThreadedExecutor(context=context)
    nodes = {}
    for name, cls in NODE_CLASSES.items():
        values = overrides_from_yaml(params, name)
        values += [Parameter(k, value=v) for k, v in (overrides or {}).get(name, {}).items()]
        nodes[name] = cls(context=context, parameter_overrides=values)
        executor.add_node(nodes[name])
    return InProcessGraph(nodes, executor)
