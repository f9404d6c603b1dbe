"""ros2 launch twokpi_bringup twokpi.launch.py [mode:=lockstep|realtime] [record:=NAME]
                                              [view:=true] [fifo:=PRIORITY]

The same nodes with the same arguments as twokpi-graph: both come from
twokpi_bringup.graph (NODES and Graph.command), so the two cannot drift. One difference,
as no graph script is there to start the paused simulator once every node is matched:
the simulator starts as soon as its control chain is connected (start_paused:=false).
The control chain's real-time priority follows twokpi-graph's rule (`fifo`, empty: 10 in
realtime mode where the system allows it) and reaches the nodes in their environment.
launch is imported inside generate_launch_description only: this file imports without
ROS 2's launch installed (it is not on PyPI).
"""

from twokpi.view import DEFAULT_PORT
from twokpi_bringup.graph import Graph, chain_priority, fifo_arg

#: Console scripts of the twokpi package (setup.cfg installs them in lib/twokpi).
PACKAGE = "twokpi"
ARGUMENTS = (("mode", "lockstep", "simulator timing: lockstep or realtime"),
             ("record", "", "record the graph to bags/NAME/ (empty: no recording)"),
             ("view", "false", "serve the graph to Foxglove (twokpi-view, port 8765)"),
             ("fifo", "", "SCHED_FIFO priority of the control chain, 0 for none (empty: 10 "
                          "in realtime mode where allowed)"))
#: What a launch adds to Graph.command: see the module docstring.
LAUNCH_OVERRIDES = {"sim": ["-p", "start_paused:=false"]}


def graph_for(mode: str, record: str, view: str, fifo: str = "") -> Graph:
    """The Graph whose node list, command lines and priorities the launch runs."""
    return Graph(mode=mode, record=record or None, overrides=LAUNCH_OVERRIDES,
                 view_port=DEFAULT_PORT if view.lower() in ("true", "1", "yes") else None,
                 fifo=chain_priority(fifo_arg(fifo) if fifo else None, mode))


def node_actions(graph: Graph) -> list:
    from launch_ros.actions import Node

    # The command line minus its executable: --params-file ... --ros-args -p ...
    return [Node(package=PACKAGE, executable=executable, output="screen",
                 arguments=graph.command(executable, node)[1:],
                 additional_env=graph.priority_env((node,)))
            for executable, node in graph.nodes()]


def generate_launch_description():
    from launch import LaunchDescription
    from launch.actions import DeclareLaunchArgument, OpaqueFunction
    from launch.substitutions import LaunchConfiguration

    def nodes(context):
        values = [LaunchConfiguration(name).perform(context) for name, _, _ in ARGUMENTS]
        return node_actions(graph_for(*values))

    return LaunchDescription(
        [DeclareLaunchArgument(name, default_value=default, description=text)
         for name, default, text in ARGUMENTS] + [OpaqueFunction(function=nodes)])
