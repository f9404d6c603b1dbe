"""rosbag2 BagMetadata (version 9, ROS 2 Jazzy) built and written as YAML.

The same document goes twice into a bag, as rosbag2 does: inside the MCAP file as the
Metadata record "rosbag2" (key "serialized_metadata", the bare mapping) and beside it as
``metadata.yaml`` (the mapping under ``rosbag2_bagfile_information``). rosbag2 reads the
version from it to decide how to parse the channels' QoS; `ros2 bag info/play` and
`rosbags` read metadata.yaml to find the files of a bag folder.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from twokpi.bag.qos import QosProfile

METADATA_VERSION = 9
#: What rosbag2 reports as starting time when nothing was recorded (time_point::max()).
NO_TIME = 2**63 - 1


@dataclass
class TopicInfo:
    """One recorded topic as rosbag2 describes it."""

    name: str
    type: str
    offered_qos_profiles: list[QosProfile] = field(default_factory=list)
    type_description_hash: str = ""
    serialization_format: str = "cdr"
    message_count: int = 0

    def to_dict(self) -> dict:
        """The ``topics_with_message_count`` entry of this topic."""
        return {
            "topic_metadata": {
                "name": self.name,
                "type": self.type,
                "serialization_format": self.serialization_format,
                "offered_qos_profiles": [q.to_dict() for q in self.offered_qos_profiles],
                "type_description_hash": self.type_description_hash,
            },
            "message_count": self.message_count,
        }


def bag_metadata(
    file_name: str,
    topics: list[TopicInfo],
    start_ns: int | None,
    end_ns: int | None,
    custom_data: dict[str, str] | None = None,
) -> dict:
    """The BagMetadata mapping of a one-file bag; start/end None when it is empty."""
    count = sum(t.message_count for t in topics)
    start = NO_TIME if start_ns is None else start_ns
    duration = 0 if start_ns is None or end_ns is None else end_ns - start_ns
    return {
        "version": METADATA_VERSION,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": count,
        "topics_with_message_count": [t.to_dict() for t in topics],
        # rosbag2 writes empty strings for an uncompressed bag (MCAP chunk compression is
        # the storage plugin's business and does not show here).
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [file_name],
        "files": [
            {
                "path": file_name,
                "starting_time": {"nanoseconds_since_epoch": start},
                "duration": {"nanoseconds": duration},
                "message_count": count,
            }
        ],
        "custom_data": dict(custom_data) if custom_data else None,
        "ros_distro": os.environ.get("ROS_DISTRO", "jazzy"),
    }


class _BlockDumper(yaml.SafeDumper):
    """Indents list items under their key, as yaml-cpp (and so rosbag2) does."""

    def increase_indent(self, flow: bool = False, indentless: bool = False):
        return super().increase_indent(flow, False)


def dump_yaml(data: dict) -> str:
    """Block-style YAML, keys in insertion order."""
    return yaml.dump(data, Dumper=_BlockDumper, sort_keys=False, default_flow_style=False,
                     allow_unicode=True, width=1 << 16)


def write_metadata_file(bag_dir: Path, metadata: dict) -> Path:
    """Write ``metadata.yaml`` atomically (a reader never sees half a file)."""
    path = bag_dir / "metadata.yaml"
    tmp = path.with_name("metadata.yaml.tmp")
    tmp.write_text(dump_yaml({"rosbag2_bagfile_information": metadata}), encoding="utf-8")
    tmp.replace(path)
    return path
