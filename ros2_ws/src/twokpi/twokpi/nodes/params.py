"""Node parameters: declared by type, valued by the graph's parameters YAML.

The YAML (twokpi_bringup/config/twokpi.yaml) is the only place defaults live. A node
started without it, or with a parameter missing or of the wrong type, stops with a
one-line ConfigError instead of running on a silent default.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.exceptions import InvalidParameterTypeException, ParameterUninitializedException
from rclpy.node import Node
from rclpy.parameter import Parameter

from twokpi.nodes.runner import ConfigError

_TYPES = {
    float: Parameter.Type.DOUBLE,
    int: Parameter.Type.INTEGER,
    bool: Parameter.Type.BOOL,
    str: Parameter.Type.STRING,
    list: Parameter.Type.DOUBLE_ARRAY,
}


def require(node: Node, name: str, kind: type, description: str = "") -> Any:
    """Declare parameter `name` of type `kind` and return its value (ConfigError if unset)."""
    try:
        node.declare_parameter(name, _TYPES[kind], ParameterDescriptor(description=description))
    except InvalidParameterTypeException as err:
        raise ConfigError(f"parameter '{name}' of node '{node.get_name()}': {err}") from None
    try:
        value = node.get_parameter(name).value
    except ParameterUninitializedException:
        value = None
    if value is None:
        raise ConfigError(
            f"parameter '{name}' of node '{node.get_name()}' is not set "
            "(start the node with the graph's parameters file, or give -p {name}:=...)"
        )
    if kind is float:
        value = float(value)
    if kind is list:
        value = [float(v) for v in value]
    return value


def overrides_from_yaml(path: str | Path, node_name: str) -> list[Parameter]:
    """The parameters the YAML gives `node_name` (its own section over the /** section)."""
    data = yaml.safe_load(Path(path).read_text()) or {}
    merged: dict[str, Any] = {}
    for section in ("/**", node_name, "/" + node_name):
        merged.update((data.get(section) or {}).get("ros__parameters", {}))
    return [Parameter(name, value=value) for name, value in merged.items()]
