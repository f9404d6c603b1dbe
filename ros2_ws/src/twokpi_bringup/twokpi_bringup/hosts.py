"""Two "hosts" on one machine: Linux network namespaces linked by a private veth pair.

The robot computer (simulator, derivator) and the control computer (controllers,
planner, recorder, swing client) each get a network namespace of their own holding only
its loopback and one end of a veth pair, addressed on a private /30 (ADDRESSES). The veth
pair is created directly between the two namespaces and nothing is ever added to the
root namespace, so no packet of the split graph can reach a real interface.

DDS between them is what docs/multi-host.md recommends for two real computers:
ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST plus ROS_STATIC_PEERS=<the other host>. Fast DDS
tells hosts apart by a host id hashed from their IPv4 addresses, so the two namespaces
count as two machines and their data goes over UDP on the veth, not through the shared
memory transport (/dev/shm is shared between namespaces). That needs the veth RUNNING
before any node starts: Fast DDS skips interfaces that are not, and a participant that
sees none then takes the loopback-only identity and announces 127.0.0.1 to the other
host, where it leads nowhere (seen as a lost discovery). Hence `_wait_running`.

Namespaces are named twokpi-<owner pid>x<random>-<host>, so parallel runs never collide
and sets left by a run that was killed (SIGKILL leaves no chance to clean up) are found
and removed by the next run (`clean_stale`) or by `twokpi-hosts clean`.
"""

from __future__ import annotations

import argparse
import atexit
import json
import os
import secrets
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

ROBOT, CONTROL = "robot", "control"
HOSTS = (ROBOT, CONTROL)
#: Private addresses on the veth link (a /30 of a range unusual enough not to shadow a
#: real network, which the namespaces could not reach anyway).
ADDRESSES = {ROBOT: "10.213.0.1", CONTROL: "10.213.0.2"}
PREFIX_LENGTH = 30
#: Where each node of the graph runs: the drives and the encoder pipeline on the robot
#: computer, the control software on the other. The recorder may go on either. The
#: view (twokpi-view) serves on the control host's own loopback.
PLACEMENT = {"sim": ROBOT, "derivator": ROBOT, "pendulum_controller": CONTROL,
             "joint_controller": CONTROL, "planner": CONTROL, "recorder": CONTROL,
             "view": CONTROL}
NETNS_DIR = Path("/run/netns")
NAME = "twokpi"


class HostsError(RuntimeError):
    """Why the hosts cannot be made or used, in one line for the user."""


#: The capabilities (linux/capability.h) that making the hosts takes: the namespaces and
#: their mount points under /run/netns, and the veth link in them.
NEEDED_CAPABILITIES = {"CAP_SYS_ADMIN": 21, "CAP_NET_ADMIN": 12}
#: Run in a child: whether the kernel lets this process make a network namespace (a
#: container can hold the capabilities and still refuse it, by seccomp or user namespace).
_UNSHARE = ("import ctypes, os, sys; libc = ctypes.CDLL(None, use_errno=True); "
            "failed = libc.unshare(0x40000000); "  # CLONE_NEWNET
            "print(os.strerror(ctypes.get_errno()) if failed else ''); sys.exit(bool(failed))")


def effective_capabilities(status: str | None = None) -> int:
    """The CapEff mask of this process (/proc/self/status)."""
    status = Path("/proc/self/status").read_text() if status is None else status
    line = next(line for line in status.splitlines() if line.startswith("CapEff:"))
    return int(line.split()[1], 16)


def netns_refused() -> str:
    """'' if this process can make the hosts, else why not, in one line."""
    if shutil.which("ip") is None:
        return "the `ip` command (iproute2) is missing"
    caps = effective_capabilities()
    missing = [name for name, bit in NEEDED_CAPABILITIES.items() if not caps >> bit & 1]
    if missing:
        return (f"network namespaces need {' and '.join(missing)}, which this process "
                "lacks: run it with sudo (a container must grant them too)")
    probe = subprocess.run([sys.executable, "-c", _UNSHARE], capture_output=True, text=True)
    if probe.returncode:
        return f"this system refuses a new network namespace: {probe.stdout.strip()}"
    return ""


def require_netns() -> None:
    """HostsError saying why if the hosts cannot be made here (netns_refused)."""
    refused = netns_refused()
    if refused:
        raise HostsError(refused)


def _ip(*args: str) -> str:
    result = subprocess.run(["ip", *args], capture_output=True, text=True)
    if result.returncode:
        raise HostsError(f"ip {' '.join(args)}: {result.stderr.strip()}")
    return result.stdout


def _new_run_id() -> str:
    # pid (up to 7 digits) + 'x' + 4 hex: the veth names stay within 15 characters.
    return f"{os.getpid()}x{secrets.token_hex(2)}"


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


@dataclass
class Hosts:
    """One set of hosts; a context manager that creates them and always removes them."""

    run_id: str = field(default_factory=_new_run_id)
    created: bool = False

    def netns(self, host: str) -> str:
        return f"{NAME}-{self.run_id}-{host}"

    def veth(self, host: str) -> str:
        return f"tk{self.run_id}{host[0]}"

    def prefix(self, host: str) -> list[str]:
        """The command prefix that runs a command on `host`."""
        return ["ip", "netns", "exec", self.netns(host)]

    def env(self, host: str, base: dict[str, str] | None = None) -> dict[str, str]:
        """The environment of a ROS process on `host`: discovery on its own loopback and
        by unicast to the other host; everything else (ROS_DOMAIN_ID...) from `base`."""
        env = dict(os.environ if base is None else base)
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        env["ROS_STATIC_PEERS"] = ";".join(ADDRESSES[h] for h in HOSTS if h != host)
        return env

    def exists(self) -> bool:
        return all((NETNS_DIR / self.netns(h)).exists() for h in HOSTS)

    def create(self) -> None:
        require_netns()
        clean_stale()
        self.created = True  # from here on, destroy() undoes whatever was made
        try:
            for host in HOSTS:
                _ip("netns", "add", self.netns(host))
            _ip("link", "add", self.veth(ROBOT), "netns", self.netns(ROBOT), "type", "veth",
                "peer", "name", self.veth(CONTROL), "netns", self.netns(CONTROL))
            for host in HOSTS:
                ns = self.netns(host)
                _ip("-n", ns, "addr", "add", f"{ADDRESSES[host]}/{PREFIX_LENGTH}",
                    "dev", self.veth(host))
                _ip("-n", ns, "link", "set", "lo", "up")
                _ip("-n", ns, "link", "set", self.veth(host), "up")
            self._wait_running()
        except BaseException:
            self.destroy()
            raise

    def _wait_running(self, timeout: float = 10.0) -> None:
        """Until both veth ends are operationally up (IFF_RUNNING; the kernel sets it
        asynchronously after `link set up`). Polled: the kernel has no simple wait."""
        deadline = time.monotonic() + timeout
        while not all(self.link_state(h) == "UP" for h in HOSTS):
            if time.monotonic() > deadline:
                raise HostsError(f"veth link not up after {timeout:g} s")
            time.sleep(0.02)

    def link_state(self, host: str) -> str:
        """The operational state of `host`'s end of the link (UP, DOWN, LOWERLAYERDOWN)."""
        return json.loads(_ip("-j", "-n", self.netns(host), "link", "show", "dev",
                              self.veth(host)))[0]["operstate"]

    def set_link(self, up: bool) -> None:
        """Plug or unplug the cable: the robot's end of the veth up or down. The other
        end loses its carrier too; addresses and routes come back with the link."""
        _ip("-n", self.netns(ROBOT), "link", "set", "dev", self.veth(ROBOT),
            "up" if up else "down")
        if up:
            self._wait_running()

    def counters(self, host: str) -> dict[str, int]:
        """Bytes and packets through `host`'s end of the link so far."""
        stats = json.loads(_ip("-j", "-s", "-n", self.netns(host), "link", "show", "dev",
                               self.veth(host)))[0]["stats64"]
        return {f"{way}_{kind}": stats[way][kind] for way in ("rx", "tx")
                for kind in ("bytes", "packets")}

    def pids(self, host: str) -> list[int]:
        return [int(p) for p in _ip("netns", "pids", self.netns(host)).split()]

    def destroy(self) -> None:
        """Remove the namespaces (the veth pair goes with them), first killing any
        process still in them (started by this run: a node the graph failed to stop)."""
        if not self.created:
            return
        for host in HOSTS:
            if not (NETNS_DIR / self.netns(host)).exists():
                continue
            for pid in self.pids(host):
                try:
                    os.kill(pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
            _ip("netns", "del", self.netns(host))
        self.created = False

    def describe(self) -> str:
        return ", ".join(f"{h} {self.netns(h)} ({ADDRESSES[h]})" for h in HOSTS)

    def __enter__(self) -> Hosts:
        self.create()
        atexit.register(self.destroy)
        return self

    def __exit__(self, *exc) -> None:
        atexit.unregister(self.destroy)
        self.destroy()


def running() -> list[str]:
    """Run ids of the sets of hosts present on this machine."""
    if not NETNS_DIR.is_dir():
        return []
    ids = []
    for path in sorted(NETNS_DIR.glob(f"{NAME}-*-{ROBOT}")):
        ids.append(path.name[len(NAME) + 1:-len(ROBOT) - 1])
    return ids


def clean_stale() -> list[str]:
    """Remove the sets whose owner process is gone; their run ids."""
    stale = [r for r in running() if r.split("x")[0].isdigit()
             and not _alive(int(r.split("x")[0]))]
    for run_id in stale:
        Hosts(run_id, created=True).destroy()
    return stale


def attach(run_id: str | None) -> Hosts:
    """The running set `run_id` (or the only one running), for use without owning it."""
    ids = running()
    if run_id is None:
        if len(ids) != 1:
            raise HostsError(f"{len(ids)} sets of hosts running ({', '.join(ids) or 'none'}): "
                             "say which with --run")
        run_id = ids[0]
    hosts = Hosts(run_id)
    if not hosts.exists():
        raise HostsError(f"no hosts with run id {run_id} (running: {', '.join(ids) or 'none'})")
    return hosts


def _bin(name: str) -> str:
    here = Path(sys.executable).parent / name
    return str(here) if here.exists() else name


def run_graph_on_hosts(argv: list[str]) -> int:
    """twokpi-graph --hosts: make the hosts, run the graph from the control host (its
    readiness probe has to see both), forward Ctrl-C/SIGTERM, remove the hosts."""
    try:
        require_netns()
    except HostsError as err:
        print(f"twokpi-graph: {err}", file=sys.stderr)
        return 2
    with Hosts() as hosts:
        print(f"twokpi-graph: hosts {hosts.describe()}; run id {hosts.run_id}", flush=True)
        args = [a for a in argv if a != "--hosts"] + ["--in-hosts", hosts.run_id]
        child = subprocess.Popen(hosts.prefix(CONTROL) + [_bin("twokpi-graph"), *args],
                                 env=hosts.env(CONTROL))
        # The child stops the graph in order on SIGINT; from a terminal it gets Ctrl-C
        # itself too (same process group), and a second SIGINT only repeats the request.
        forward = lambda sig, _frame: child.poll() is None and child.send_signal(sig)  # noqa: E731
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
            signal.signal(sig, forward)
        return child.wait()


def parse_args(argv):
    parser = argparse.ArgumentParser(
        prog="twokpi-hosts",
        description="Two 'hosts' on this machine as network namespaces (robot, control) "
                    "linked by a private veth pair (10.213.0.1 and .2/30); nothing is "
                    "added to the machine's own network. Needs root.")
    sub = parser.add_subparsers(dest="command")
    sub.add_parser("up", help="create a set, print how to use it, remove it on Ctrl-C "
                              "(the default)")
    run = sub.add_parser("exec", help="run a command on a host of a running set, with "
                                      "its DDS environment")
    run.add_argument("host", choices=HOSTS)
    run.epilog = "the command comes after --: twokpi-hosts exec control -- twokpi-swing swing_up"
    link = sub.add_parser("link", help="take the link between the hosts down, or up again")
    link.add_argument("state", choices=("down", "up"))
    sub.add_parser("clean", help="remove sets left by runs that died")
    for p in (run, link):
        p.add_argument("--run", metavar="ID", help="run id of the set (default: the only one)")
    return parser.parse_args(argv)


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    # The command of `exec` is everything after `--`, options and all.
    split = argv.index("--") if "--" in argv else len(argv)
    args = parse_args(argv[:split])
    args.cmd = argv[split + 1:]
    try:
        require_netns()
        if args.command == "exec":
            if not args.cmd:
                raise HostsError("exec: no command given (twokpi-hosts exec HOST -- CMD ...)")
            hosts = attach(args.run)
            os.execvpe("ip", hosts.prefix(args.host) + args.cmd, hosts.env(args.host))
        if args.command == "link":
            attach(args.run).set_link(args.state == "up")
            return 0
        if args.command == "clean":
            print(f"twokpi-hosts: removed {len(clean_stale())} stale set(s)")
            return 0
        return _hold()
    except HostsError as err:
        print(f"twokpi-hosts: {err}", file=sys.stderr)
        return 2


def _hold() -> int:
    # Blocked from the start, so that a Ctrl-C while the hosts are being made still
    # reaches sigwait below and they are removed.
    stops = {signal.SIGINT, signal.SIGTERM, signal.SIGHUP}
    signal.pthread_sigmask(signal.SIG_BLOCK, stops)
    with Hosts() as hosts:
        print(f"twokpi-hosts: up: {hosts.describe()}; run id {hosts.run_id}\n"
              "  run a command on a host:  twokpi-hosts exec robot -- CMD ...\n"
              "  unplug / replug the link: twokpi-hosts link down | up\n"
              "Ctrl-C removes them.", flush=True)
        signal.sigwait(stops)
    print("twokpi-hosts: removed", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
