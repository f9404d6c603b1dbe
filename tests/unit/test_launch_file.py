"""twokpi.launch.py: imports without launch, and starts what twokpi-graph starts.

ROS 2's launch and launch_ros are not on PyPI. The file imports them only inside
generate_launch_description, so it is imported here as it is; to run that function,
this test (and only this test) puts a tiny stand-in of the four launch classes it uses
into sys.modules, each recording its arguments.
"""

import runpy
import sys
import types
from pathlib import Path

import pytest
from twokpi_bringup.graph import graph_from, parse_args

LAUNCH_FILE = (Path(__file__).resolve().parents[2]
               / "ros2_ws/src/twokpi_bringup/launch/twokpi.launch.py")


class _Recorded:
    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


class _LaunchConfiguration(_Recorded):
    def perform(self, context):
        return context[self.args[0]]


@pytest.fixture
def launch_stub(monkeypatch):
    names = {"launch": {"LaunchDescription": _Recorded},
             "launch.actions": {"DeclareLaunchArgument": _Recorded, "OpaqueFunction": _Recorded},
             "launch.substitutions": {"LaunchConfiguration": _LaunchConfiguration},
             "launch_ros": {}, "launch_ros.actions": {"Node": _Recorded}}
    for name, attrs in names.items():
        module = types.ModuleType(name)
        module.__dict__.update(attrs)
        monkeypatch.setitem(sys.modules, name, module)


def test_imports_without_launch():
    for name in ("launch", "launch_ros"):
        assert name not in sys.modules
    module = runpy.run_path(str(LAUNCH_FILE))
    assert callable(module["generate_launch_description"])
    assert "launch" not in sys.modules


@pytest.mark.parametrize("values, cli", [
    ({"mode": "lockstep", "record": "", "view": "false", "fifo": ""}, []),
    ({"mode": "realtime", "record": "run1", "view": "true", "fifo": ""},
     ["--mode", "realtime", "--record", "run1", "--view"]),
    ({"mode": "realtime", "record": "", "view": "false", "fifo": "0"},
     ["--mode", "realtime", "--fifo", "0"]),
])
def test_nodes_and_arguments_equal_twokpi_graphs(launch_stub, values, cli):
    module = runpy.run_path(str(LAUNCH_FILE))
    description = module["generate_launch_description"]()
    actions = description.args[0]
    declared = {a.args[0]: a.kwargs["default_value"] for a in actions[:-1]}
    assert declared == {"mode": "lockstep", "record": "", "view": "false", "fifo": ""}
    nodes = actions[-1].kwargs["function"](values)
    launched = [(n.kwargs["package"], n.kwargs["executable"], n.kwargs["arguments"])
                for n in nodes]
    # twokpi-graph given the launch's one documented override (see the launch file).
    graph = graph_from(parse_args([*cli, "--set", "sim:start_paused:=false"]))
    assert launched == [("twokpi", exe, graph.command(exe, node)[1:])
                        for exe, node in graph.nodes()]
    # the chain's priority, as twokpi-graph gives it to each process
    assert [n.kwargs["additional_env"] for n in nodes] == [
        graph.priority_env((node,)) for _, node in graph.nodes()]
    assert [exe for _, exe, _ in launched][:5] == [
        "twokpi-sim", "twokpi-derivator", "twokpi-pendulum-controller",
        "twokpi-joint-controller", "twokpi-planner"]
    assert ("twokpi-view" in [exe for _, exe, _ in launched]) == (values["view"] == "true")
    assert ("twokpi-record" in [exe for _, exe, _ in launched]) == bool(values["record"])
