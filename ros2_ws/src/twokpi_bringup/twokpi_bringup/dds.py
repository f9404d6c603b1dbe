"""The Fast DDS profile a graph's processes start with, so that discovery takes a
fraction of a second instead of a few.

Measured with `twokpi-graph --verbose` on 2 cores: of five nodes built within 0.2 s of
each other, two or three appeared to the graph 2.5 s after the others, at Fast DDS's
periodic events (3 s apart by default). Two settings bring every node in within the
start's noise (all seen 2.2 to 3.1 s after exec, ready 3.4 to 4.3 s, against 5 to 6 s):
- every participant announces itself every 0.2 s (leaseAnnouncement; default 3 s), so
  that one whose first announcements were missed is found at the next;
- the writer of `ros_discovery_info` (which node has which entities: what the graph view
  and node names are made of) sends its heartbeat every 0.1 s (default 3 s), so that a
  reader that matched it after its last sample asks for it at once.
A third makes a node's stop take a quarter of a second instead of more than one: every
other writer sends its heartbeat every 0.1 s too. A reliable reader acknowledges what it
has at a heartbeat, and a stopping node waits for those acknowledgements, so that the
recorder has its last messages (nodes/runner.flush_publishers). With the default it waited
out its 1 s limit at nearly every stop: a recorded graph's stop took 3.6 s, now 1.8 s. The
realtime graph's CPU and missed instants did not change (bench_realtime, side by side).
A fourth keeps a newcomer from stalling a running realtime graph: every participant
receives over UDP (loopback, within the machine) only, never through Fast DDS's shared
memory transport, which rmw_fastrtps adds for the LOCALHOST range whatever a profile or
FASTDDS_BUILTIN_TRANSPORTS says. A process sending to a shared-memory port for the first
time opens it, and opening checks that the port's listeners are alive: if one has not
woken since the port's watchdog last looked, the opener sleeps a third of the health
check's timeout (333 ms by default) before it looks again, holding the participant's send
lock, so that every send of that process waits. A fresh port passes at once; under load a
newcomer is matched late, after its first watchdog pass, and the chain's sends waited
0.3 to 0.55 s: the drive tripped (docs/faults.md, "A newcomer under load").
A port is also where a killed process leaves a zombie that its restarted successor can
inherit. With only a UDP receive locator a participant has no shared-memory port of its
own and announces none, so no other process opens one of its. Sending to a participant
without this profile (a user's own tool) still goes through that one's shared memory.
A profiles file the user chose (FASTRTPS_DEFAULT_PROFILES_FILE or
FASTDDS_DEFAULT_PROFILES_FILE) is used instead,
untouched; discovery's range (ROS_AUTOMATIC_DISCOVERY_RANGE) is not changed.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from collections.abc import Mapping, MutableMapping
from pathlib import Path

PROFILES_ENV = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")
PROFILE = """<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="twokpi_graph" is_default_profile="true">
    <rtps>
      <defaultUnicastLocatorList>
        <locator><udpv4/></locator>
      </defaultUnicastLocatorList>
      <builtin>
        <discovery_config>
          <leaseAnnouncement><sec>0</sec><nanosec>200000000</nanosec></leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
  <data_writer profile_name="twokpi_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
  <data_writer profile_name="ros_discovery_info">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
"""


def use_graph_profile(env: MutableMapping[str, str] = os.environ) -> str | None:
    """Point `env` (before rclpy starts; the nodes inherit it) at PROFILE; the file's
    path, or None where the user's own profiles file is set."""
    if any(env.get(name) for name in PROFILES_ENV):
        return None
    digest = hashlib.sha256(PROFILE.encode()).hexdigest()[:12]
    path = Path(tempfile.gettempdir()) / f"twokpi-fastdds-{digest}.xml"
    if not path.exists():  # named by its content: written once, read by every graph
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(PROFILE)
        tmp.replace(path)
    env[PROFILES_ENV[0]] = str(path)
    return str(path)


def profile_in_use(env: Mapping[str, str] = os.environ) -> str | None:
    """The profiles file the processes started with `env` load (ours or the user's)."""
    return next((env[name] for name in PROFILES_ENV if env.get(name)), None)
