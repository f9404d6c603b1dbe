"""twokpi-graph: start the whole node graph as separate processes, like a launch file.

Each node runs as its own process with the graph's parameters file, unless a process
group puts several nodes in one process (a container, twokpi_bringup/container.py:
still separate nodes on the same topics). The groups come from the YAML's
`twokpi_graph` section (`process_groups`) or from `--group`. The script waits
until every node is up and every link of the graph is matched (publishers and
subscriptions seen on both ends, the /plan service available): no fixed sleep. Ctrl-C
(or SIGTERM) is forwarded to every node; the script then waits for them to exit
(the recorder closes its bag). If a node dies, the others keep running, the death is
reported, and with --respawn the node is started again (twokpi_bringup/supervise.py).
With --view, twokpi-view serves the graph to Foxglove as one more node. In realtime
mode (or with --fifo N) the control chain (REALTIME_CHAIN) runs under SCHED_FIFO once
built (nodes/realtime.py), as a real robot's control loop would. The launch file
(twokpi_bringup/launch/twokpi.launch.py) starts the same nodes with `Graph.command`.
"""

from __future__ import annotations

import argparse
import ctypes
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from twokpi.nodes.param_schema import SHARED
from twokpi.nodes.qos import DIAGNOSTICS, STREAM
from twokpi.nodes.realtime import FIFO_ENV, check_fifo, fifo_priority
from twokpi.nodes.runner import IN_GRAPH, TEARDOWN_CUT, TEARDOWN_LIMIT, ended_cleanly
from twokpi.rosenv import apply_ros_defaults
from twokpi.view import DEFAULT_HOST, DEFAULT_PORT, tcp_port

from twokpi_bringup import hosts as netns
from twokpi_bringup import params_file
from twokpi_bringup.dds import profile_in_use, use_graph_profile
from twokpi_bringup.domain import open_graph_domain, take_domain
from twokpi_bringup.phases import Phases
from twokpi_bringup.supervise import Supervisor

#: (executable, node name) of every node, in start order.
NODES = (
    ("twokpi-sim", "sim"),
    ("twokpi-derivator", "derivator"),
    ("twokpi-pendulum-controller", "pendulum_controller"),
    ("twokpi-joint-controller", "joint_controller"),
    ("twokpi-planner", "planner"),
)
#: The nodes on the path from a measurement to its torque: those --fifo makes real-time.
#: The planner (30 ms of planning per request) and the recorder, view and probes stay
#: at normal priority, so that they never hold a core the chain needs.
REALTIME_CHAIN = ("sim", "derivator", "pendulum_controller", "joint_controller")
#: Their priority in realtime mode unless --fifo says otherwise.
REALTIME_PRIORITY = 10
RECORDER = ("twokpi-record", "recorder")
VIEW = ("twokpi-view", "view")

#: (topic, publishers, subscriptions) that must be matched before the graph is ready.
LINKS = (
    ("/encoders", 1, 2),
    ("/joint_states", 1, 2),
    ("/joint_velocity_setpoint", 1, 1),
    ("/joint_efforts", 1, 1),
    ("/reference", 1, 2),
    ("/pendulum_state", 1, 0),
    ("/pendulum_controller/mode", 1, 2),
    ("/emergency_stop/active", 1, 2),
    ("/drive/fault/active", 1, 3),
    ("/clock", 1, 4),
)


def _die_with_parent() -> None:
    """In the child: get SIGTERM if the graph script dies, so no node is left orphaned."""
    libc = ctypes.CDLL("libc.so.6", use_errno=True)
    libc.prctl(PR_SET_PDEATHSIG, signal.SIGTERM)


PR_SET_PDEATHSIG = 1


def _bin(name: str) -> str:
    """The console script next to this interpreter (the venv), else the one on PATH."""
    here = Path(sys.executable).parent / name
    return str(here) if here.exists() else name


@dataclass
class Graph:
    """The node processes of one graph; use as a context manager."""

    params: Path = field(default_factory=params_file)
    mode: str = "lockstep"
    record: str | None = None
    bag_dir: Path = Path("bags")
    overrides: dict[str, list[str]] = field(default_factory=dict)
    env: dict[str, str] | None = None
    log_dir: Path | None = None
    view_port: int | None = None  # serve the graph to Foxglove on this port (twokpi-view)
    #: Nodes sharing a process (a container); nodes in no group run alone. None: the
    #: YAML's `twokpi_graph` section decides.
    groups: tuple[tuple[str, ...], ...] | None = None
    #: With hosts (hosts.py), each node runs on the host `placement` names.
    hosts: netns.Hosts | None = None
    placement: dict[str, str] = field(default_factory=lambda: dict(netns.PLACEMENT))
    #: SCHED_FIFO priority of the REALTIME_CHAIN's processes (0: normal scheduling).
    fifo: int = 0
    procs: dict[str, subprocess.Popen] = field(default_factory=dict)

    def __post_init__(self):
        if self.groups is not None:
            self.groups = check_groups(self.groups)

    def processes(self) -> list[tuple[str, tuple[str, ...]]]:
        """(process name, its nodes) in start order: a group is named 'a+b'."""
        if self.groups is None:  # read when first needed: the YAML may be the image's
            self.groups = check_groups(groups_from_yaml(self.params))
        grouped = {n: g for g in self.groups for n in g}
        out, seen = [], set()
        for _, node in self.nodes():
            group = grouped.get(node, (node,))
            if group not in seen:
                seen.add(group)
                out.append(("+".join(group), group))
            if self.hosts and len({self.placement[n] for n in group}) > 1:
                raise ValueError(f"process group {'+'.join(group)} spans two hosts; with "
                                 "--hosts a group's nodes must run on one host")
        return out

    def process_of(self, node: str) -> str:
        return next(name for name, group in self.processes() if node in group)

    def command(self, executable: str, node: str) -> list[str]:
        ros = self._ros_args(node)
        if node == "recorder":
            # Records every topic of the graph, stamped in sim time like the graph.
            cmd = [_bin(executable), "--name", str(self.record), "--root", str(self.bag_dir),
                   "--use-sim-time"]
        elif node == "view":
            cmd = [_bin(executable), "--port", str(self.view_port)]
        else:
            cmd = [_bin(executable), "--params-file", str(self.params)]
        return cmd + (["--ros-args", *ros] if ros else [])

    def container_command(self, group: tuple[str, ...]) -> list[str]:
        """twokpi-container for `group`, each node's overrides qualified by its name."""
        ros = []
        for node in group:
            args = self._ros_args(node)
            for i, arg in enumerate(args):
                ros.append(f"{node}:{arg}" if i and args[i - 1] in ("-p", "--param") else arg)
        return ([_bin("twokpi-container"), *group, "--params-file", str(self.params)]
                + (["--ros-args", *ros] if ros else []))

    def _ros_args(self, node: str) -> list[str]:
        ros = list(self.overrides.get(node, []))
        if node in {n for _, n in NODES}:  # the nodes that read the parameters file
            ros = [*self.overrides.get(EVERY_NODE, []), *ros]
        if node == "sim":
            ros = ["-p", f"mode:={self.mode}", "-p", "start_paused:=true", *ros]
        if node == "joint_controller":
            # Its deadlines follow the simulator's timing (core/control_instants.py).
            ros = ["-p", f"mode:={self.mode}", *ros]
        if node == "recorder":
            # As deep as the publishers' history (nodes/qos.py): a recorder that falls
            # behind under load catches up instead of dropping samples.
            ros = ["-p", f"queue_depth:={STREAM.depth}", *ros]
        return ros

    def nodes(self):
        return (NODES + ((RECORDER,) if self.record else ())
                + ((VIEW,) if self.view_port is not None else ()))

    def parameter(self, node: str, name: str):
        """The value `node` starts with for its parameter `name`: an override's (text),
        else the parameters file's (None if neither sets it)."""
        ros = self.overrides.get(node, [])
        for flag, item in zip(ros, ros[1:]):
            if flag == "-p" and item.startswith(f"{name}:="):
                return item.split(":=", 1)[1]
        import yaml

        section = yaml.safe_load(Path(self.params).read_text()).get(node) or {}
        return (section.get("ros__parameters") or {}).get(name)

    def start(self) -> None:
        if self.log_dir:
            self.log_dir.mkdir(parents=True, exist_ok=True)
        # The recorder starts first so that it sees every message from the first one.
        for name, _ in sorted(self.processes(), key=lambda p: p[0] != "recorder"):
            self._spawn(name, log_mode="w")

    def restart(self, node: str) -> None:
        """Start `node` (its whole process) again after it exited (or was killed); the
        others keep running.

        Its log file, if any, is appended to. The caller waits for it as for any node
        (its inputs matched, e.g. its first message seen).
        """
        name = self.process_of(node)
        if name in self.procs and self.procs[name].poll() is None:
            raise RuntimeError(f"node {node} is still running")
        self._spawn(name, log_mode="a")

    def _spawn(self, name: str, log_mode: str) -> None:
        group = dict(self.processes())[name]
        if len(group) == 1:
            executable = {n: exe for exe, n in self.nodes()}[name]
            cmd = self.command(executable, name)
        else:
            cmd = self.container_command(group)
        env = self.environment(group)
        if self.hosts:  # one host per group (processes() checks it)
            cmd = self.hosts.prefix(self.placement[group[0]]) + cmd
            env = self.hosts.env(self.placement[group[0]], env)
        out = open(self.log_dir / f"{name}.log", log_mode) if self.log_dir else None
        self.procs[name] = subprocess.Popen(
            cmd, env=env, stdin=subprocess.DEVNULL, stdout=out, stderr=subprocess.STDOUT,
            # Own process group: Ctrl-C in a terminal reaches us and we forward it in
            # order. Not a session of its own: the kernel shares the CPU fairly between
            # sessions (autogroups) whatever their nice, so a graph started with `nice`
            # would run its nodes at full weight (scripts/test.sh relies on it).
            process_group=0, preexec_fn=_die_with_parent)
        if out:
            out.close()

    def environment(self, group: tuple[str, ...]) -> dict[str, str]:
        """The environment of the process running `group`."""
        env = dict(os.environ if self.env is None else self.env)
        env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        env[IN_GRAPH] = "1"  # the domain is checked here, not again by every node
        env.pop(FIFO_ENV, None)
        env.update(self.priority_env(group))
        return env

    def priority_env(self, group: tuple[str, ...]) -> dict[str, str]:
        """What the process running `group` is told of real-time priority."""
        if self.fifo and set(group) & set(REALTIME_CHAIN):
            return {FIFO_ENV: str(self.fifo)}
        return {}

    def dead(self) -> dict[str, int]:
        return {name: p.returncode for name, p in self.procs.items() if p.poll() is not None}

    def wait_ready(self, context, timeout: float = 60.0,
                   phase: Callable[[str], None] = lambda _: None) -> None:
        """Block until every node and link is up, then start the (paused) simulator.

        Ready means: every node is in the graph, every link has its publishers and
        subscriptions, /plan answers, and every node has reported on /diagnostics that
        its input subscriptions are matched (DDS matching trails the graph view).
        `phase` is told when each node appears and when each of these holds.
        RuntimeError naming what is missing after `timeout` wall seconds.
        """
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from std_srvs.srv import Trigger
        from twokpi_interfaces.srv import PlanManeuver

        probe = Node("graph_probe", context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(probe)
        connected: dict[str, bool] = {}
        matched: dict[str, int] = {}  # subscriptions each periodic output's writer matched

        def on_diagnostics(msg: DiagnosticArray) -> None:
            for status in msg.status:
                values = {kv.key: kv.value for kv in status.values}
                connected[status.name] = values.get("inputs_connected") == "True"
                for key, value in values.items():
                    if key.startswith("subscribers "):
                        matched[key.split(" ", 1)[1]] = int(value)

        probe.create_subscription(DiagnosticArray, "/diagnostics", on_diagnostics, DIAGNOSTICS)
        client = probe.create_client(PlanManeuver, "/plan")
        start = probe.create_client(Trigger, "/sim/start")
        deadline = time.monotonic() + timeout
        missing = ["(not checked yet)"]
        told: set[str] = set()

        def tell(what: str, done: bool) -> None:
            if done and what not in told:
                told.add(what)
                phase(what)

        try:
            while time.monotonic() < deadline:
                if self.dead():
                    raise RuntimeError(f"node process exited during start-up: {self.dead()}")
                names = set(probe.get_node_names())
                for _, node in self.nodes():
                    tell(f"node {node} in the graph", node in names)
                links = self._missing(probe, client, names) + (
                    [] if start.service_is_ready() else ["service /sim/start"])
                inputs = [f"matched inputs of {n}" for _, n in NODES if not connected.get(n)]
                writers = [f"{need} subscriptions matched by the writer of {topic}"
                           for topic, need in self._stream_subscribers(probe)
                           if matched.get(topic, 0) < need]
                tell("every link and service seen", not links)
                tell("every node's inputs matched", not inputs)
                tell("every stream's writer matched", not writers)
                missing = links + inputs + writers
                if not missing:
                    future = start.call_async(Trigger.Request())
                    while not future.done() and time.monotonic() < deadline:
                        executor.spin_once(timeout_sec=0.1)
                    if future.done():
                        phase("simulator started (/sim/start answered)")
                        return
                    missing = ["an answer from /sim/start"]
                    break
                # Wakes on any message (diagnostics); the graph view has no event here.
                executor.spin_once(timeout_sec=0.02)
        finally:
            executor.remove_node(probe)
            probe.destroy_node()
        raise RuntimeError(f"graph not ready after {timeout:g} s: missing {', '.join(missing)}")

    def _stream_subscribers(self, probe) -> list[tuple[str, int]]:
        """(topic, subscriptions its writer must have matched) of the periodic outputs
        (health.PERIODIC_OUTPUTS): every subscription the ROS graph shows that can match
        the writer, a view's or a test probe's as well as the graph's own (which
        `_missing` requires to be among them, each by its node). Counting only as many
        as the graph's own, a probe's match stood in for the recorder's, still unmatched,
        and the bag lost the first messages (seen on a starved machine)."""
        from rclpy.qos import QoSCompatibility, qos_check_compatible
        from twokpi.nodes.health import PERIODIC_OUTPUTS

        needs = []
        for topic, _, _ in LINKS:
            if topic not in PERIODIC_OUTPUTS:
                continue
            writers = probe.get_publishers_info_by_topic(topic)
            needs.append((topic, sum(
                any(qos_check_compatible(w.qos_profile, r.qos_profile)[0]
                    != QoSCompatibility.ERROR for w in writers)
                for r in probe.get_subscriptions_info_by_topic(topic))))
        return needs

    def _missing(self, probe, client, names: set[str]) -> list[str]:
        """What the graph view still lacks: a node, a link's publishers, its subscriptions
        by the graph's own nodes, and the recorder's subscription of it. Each is counted
        by its node's name, so that nobody else's subscription (a view's, a probe's)
        stands in for one still missing."""
        from rclpy.qos import ReliabilityPolicy
        from twokpi.nodes.recorder import subscriptions_node

        own = {n for _, n in NODES}
        recorder = subscriptions_node(RECORDER[1])
        missing = [f"node {n}" for _, n in self.nodes() if n not in names]
        for topic, pubs, subs in LINKS:
            if probe.count_publishers(topic) < pubs:
                missing.append(f"publisher of {topic}")
            readers = probe.get_subscriptions_info_by_topic(topic)
            if sum(r.node_name in own for r in readers) < subs:
                missing.append(f"subscribers of {topic}")
            # The recorder's own subscription, reliable as every link's publisher: on
            # sim time it also follows /clock best-effort, and that one records nothing.
            if self.record and not any(
                    r.node_name == recorder
                    and r.qos_profile.reliability == ReliabilityPolicy.RELIABLE
                    for r in readers):
                missing.append(f"the recorder's subscription of {topic}")
        if not client.service_is_ready():
            missing.append("service /plan")
        return missing

    def stop(self, timeout: float = 20.0) -> dict[str, int]:
        """Stop the processes upstream first, the recorder last; return the exit codes.

        The simulator's process gets SIGINT first, the derivator's once it has exited,
        then the others together, then the recorder: a node exits only after it has
        handled the messages it had received (nodes/runner.drain_inputs) and its reliable
        subscribers, the next nodes and the recorder among them, acknowledged its last
        messages (nodes/runner.flush_publishers). So the simulator's last measurements
        are answered, and the bag holds the graph's last messages, however slowly a
        starved node gets to them. A process still running `timeout` seconds after its
        SIGINT is killed.
        """
        first = [self.process_of("sim")]
        second = [n for n in (self.process_of("derivator"),) if n not in first]
        rest = [n for n in self.procs if n not in first + second + ["recorder"]]
        codes = {}
        for group in (first, second, rest, ["recorder"]):
            group = [n for n in group if n in self.procs]
            for name in group:
                if self.procs[name].poll() is None:
                    self.procs[name].send_signal(signal.SIGINT)
            deadline = time.monotonic() + timeout
            for name in group:
                p = self.procs[name]
                try:
                    codes[name] = p.wait(timeout=max(0.1, deadline - time.monotonic()))
                except subprocess.TimeoutExpired:
                    p.kill()
                    codes[name] = p.wait()
                if codes[name] == TEARDOWN_CUT:
                    print(f"twokpi-graph: {name}: rcl's teardown of the node hung after its "
                          f"work was done; it ended itself after {TEARDOWN_LIMIT:g} s "
                          "(docs/faults.md)", file=sys.stderr, flush=True)
        return codes

    def __enter__(self):
        self.start()
        return self

    def __exit__(self, *exc):
        self.stop()


def parse_args(argv):
    parser = argparse.ArgumentParser(
        prog="twokpi-graph",
        description="Start the 2kπ node graph (simulator, derivator, both controllers, planner "
                    "and, with --record, the recorder) as separate processes, wait until it is "
                    "connected, and run until Ctrl-C. Then trigger manoeuvres with twokpi-swing.")
    parser.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep",
                        help="simulator timing (default lockstep)")
    parser.add_argument("--record", metavar="NAME", help="record the graph to bags/NAME/")
    parser.add_argument("--bag-dir", type=Path, default=Path("bags"))
    parser.add_argument("--params-file", type=Path, default=None,
                        help="parameters YAML (default: twokpi_bringup/config/twokpi.yaml)")
    parser.add_argument("--set", action="append", default=[], metavar="NODE:PARAM:=VALUE",
                        help="override a parameter of one node, e.g. --set sim:mass_scale:=1.2 "
                             "(NODE * for every node: --set '*:control_period:=0.024')")
    parser.add_argument("--view", nargs="?", type=tcp_port, const=DEFAULT_PORT, default=None,
                        metavar="PORT", help=f"serve the graph to Foxglove on "
                        f"ws://{DEFAULT_HOST}:PORT (twokpi-view; default port {DEFAULT_PORT})")
    parser.add_argument("--group", action="append", default=None, metavar="NODE,NODE",
                        help="run these nodes in one process (repeatable), e.g. --group "
                             "sim,derivator; replaces the YAML's twokpi_graph process_groups")
    parser.add_argument("--no-groups", action="store_true",
                        help="a process per node, whatever the YAML says")
    parser.add_argument("--timeout", type=float, default=60.0,
                        help="wall seconds to wait for the graph to connect (default 60)")
    parser.add_argument("--respawn", action="store_true",
                        help="start a node again when its process dies (the recorder "
                             "excepted); without it a dead node is only reported")
    parser.add_argument("--fifo", type=fifo_arg, default=None, metavar="PRIORITY",
                        help="run the control chain (simulator, derivator, both controllers) "
                             "under SCHED_FIFO at this priority once started (1-98, 0 for "
                             "normal scheduling; needs root or CAP_SYS_NICE). Default: "
                             f"{REALTIME_PRIORITY} with --mode realtime where allowed (else "
                             "a warning), 0 in lockstep")
    parser.add_argument("--hosts", action="store_true",
                        help="split the graph over two 'hosts' made as network namespaces "
                             "(simulator and derivator on 'robot', the rest on 'control'), "
                             "over DDS on a private veth link; needs root (docs/multi-host.md)")
    parser.add_argument("--recorder-host", choices=netns.HOSTS, default=netns.CONTROL,
                        help="with --hosts: where the recorder runs (default control)")
    parser.add_argument("--verbose", action="store_true",
                        help="print each start-up phase on stderr with its time since "
                             "the command started")
    parser.add_argument("--in-hosts", metavar="RUN_ID", help=argparse.SUPPRESS)
    return parser.parse_args(argv)


def fifo_arg(text: str) -> int:
    try:
        return fifo_priority(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


#: NODE of --set for every node of NODES.
EVERY_NODE = "*"


#: The parameters YAML's section of twokpi-graph's own settings (no node has this name).
GRAPH_SECTION = "twokpi_graph"


def groups_from_yaml(params: Path) -> tuple[tuple[str, ...], ...]:
    """The `twokpi_graph: process_groups` of the parameters YAML: groups separated by
    spaces, nodes by commas ("sim,derivator pendulum_controller,joint_controller");
    empty or missing: a process per node."""
    from twokpi.nodes.params import overrides_from_yaml

    values = {p.name: p.value for p in overrides_from_yaml(params, GRAPH_SECTION)}
    return parse_groups(str(values.get("process_groups") or "").split())


def parse_groups(items: list[str]) -> tuple[tuple[str, ...], ...]:
    return tuple(tuple(n.strip() for n in item.split(",") if n.strip()) for item in items)


def check_groups(groups) -> tuple[tuple[str, ...], ...]:
    """The groups as tuples; ValueError for an unknown node or one in two groups."""
    known = [n for _, n in NODES]
    seen: set[str] = set()
    out = []
    for group in groups:
        group = tuple(group)
        for node in group:
            if node not in known:
                raise ValueError(f"process group {','.join(group)}: unknown node {node!r} "
                                 f"(groups take {', '.join(known)})")
            if node in seen:
                raise ValueError(f"node {node} is in two process groups")
            seen.add(node)
        if len(group) > 1:
            out.append(group)
    return tuple(out)


def overrides_from(items: list[str]) -> dict[str, list[str]]:
    """{node: its -p arguments} from --set NODE:PARAM:=VALUE items (NODE * for all).

    A parameter several nodes read (param_schema.SHARED) must keep one value: it can
    only be set for every node at once.
    """
    out: dict[str, list[str]] = {}
    for item in items:
        node, sep, assignment = item.partition(":")
        if not sep or ":=" not in assignment:
            raise ValueError(f"--set {item!r}: expected NODE:PARAM:=VALUE")
        name = assignment.split(":=", 1)[0]
        if name in SHARED and node != EVERY_NODE:
            raise ValueError(f"--set {item!r}: {name} is one value for the whole graph; "
                             f"give it to every node with --set '{EVERY_NODE}:{assignment}'")
        out.setdefault(node, []).extend(["-p", assignment])
    return out


def chain_priority(asked: int | None, mode: str) -> int:
    """The control chain's SCHED_FIFO priority: `asked` (--fifo) if given, checked
    (PermissionError when refused); else REALTIME_PRIORITY in realtime mode where the
    system allows it, with a warning where it does not, as ros2_control does."""
    if asked is not None:
        if asked:
            check_fifo(asked)
        return asked
    if mode != "realtime":
        return 0
    try:
        check_fifo(REALTIME_PRIORITY)
    except PermissionError as err:
        print(f"twokpi-graph: warning: {err}; the control chain runs at normal priority "
              "and may miss its deadlines on a busy machine (the drive then brakes). "
              "--fifo 0 silences this.", file=sys.stderr)
        return 0
    return REALTIME_PRIORITY


def graph_from(args) -> Graph:
    """The Graph of a twokpi-graph command line; ValueError for a malformed --set,
    PermissionError for a --fifo the system refuses."""
    groups = () if args.no_groups else (
        None if args.group is None else parse_groups(args.group))
    return Graph(params=args.params_file or params_file(), mode=args.mode, record=args.record,
                 bag_dir=args.bag_dir, overrides=overrides_from(args.set), view_port=args.view,
                 groups=groups, hosts=netns.attach(args.in_hosts) if args.in_hosts else None,
                 placement={**netns.PLACEMENT, "recorder": args.recorder_host},
                 fifo=chain_priority(args.fifo, args.mode))


def main(argv=None) -> int:
    apply_ros_defaults()
    argv = sys.argv[1:] if argv is None else argv
    args = parse_args(argv)
    phase = Phases(say=(lambda line: print(f"twokpi-graph: {line}", file=sys.stderr,
                                           flush=True)) if args.verbose else None)
    phase("python and twokpi-graph's imports")
    if args.hosts:
        return netns.run_graph_on_hosts(argv)
    try:
        graph = graph_from(args)
        graph.processes()  # a bad process_groups in the YAML is a user mistake too
    except (ValueError, OSError) as err:
        print(f"twokpi-graph: {err}", file=sys.stderr)
        return 2
    use_graph_profile()
    phase(f"Fast DDS profile {profile_in_use()}")
    domain_id, _lock = take_domain("twokpi-graph")  # the lock lives as long as the graph
    phase(f"domain {domain_id} taken")
    held = open_graph_domain("twokpi-graph", domain_id, _lock, graph,
                             own_peers=args.in_hosts is not None, phase=phase)
    if held is None:
        return 2
    context = held.context
    stop = {"now": False}
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.update(now=True))
    graph.start()
    phase(f"{len(graph.procs)} node processes started")
    try:
        graph.wait_ready(context, timeout=args.timeout, phase=phase)
        pids = ", ".join(f"{name} {p.pid}" for name, p in graph.procs.items())
        print(f"twokpi-graph: ready ({args.mode}); {len(graph.nodes())} nodes in "
              f"{len(graph.procs)} processes (pids: {pids}). "
              + (f"Foxglove: ws://{DEFAULT_HOST}:{args.view}. " if args.view is not None else "")
              + "Ctrl-C stops them.", flush=True)
        supervisor = Supervisor(graph, respawn=args.respawn,
                                say=lambda line: print(line, file=sys.stderr, flush=True))
        while not stop["now"]:
            supervisor.poll()
            time.sleep(0.2)  # polling our own children; nothing to await on
    except RuntimeError as err:
        print(f"twokpi-graph: {err}", file=sys.stderr)
        return 1
    finally:
        codes = graph.stop()
        context.try_shutdown()
        print(f"twokpi-graph: stopped; exit codes {codes}", flush=True)
    return 0 if all(ended_cleanly(c) or c == -signal.SIGINT for c in codes.values()) else 1
