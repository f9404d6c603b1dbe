"""The robot model, read once from the URDF and robot.yaml (the single source of truth).

The URDF (twokpi_description/urdf/twokpi.urdf) gives geometry, inertia and limits; the
YAML gives what a URDF cannot hold: g, l_H, encoders, clocks and the rest pose (paper
§6.1). Frames: base_link is the world frame O (the rest position of S), z up.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml as _yaml


@dataclass(frozen=True, eq=False)
class Joint:
    """One URDF joint: its frame relative to the parent link and its axis in that frame."""

    name: str
    type: str
    parent: str
    child: str
    origin_xyz: np.ndarray
    origin_rot: np.ndarray
    axis: np.ndarray


@dataclass(frozen=True, eq=False)
class LinkInertia:
    """Mass, centre of mass and inertia about it, all in the link frame."""

    mass: float
    com: np.ndarray
    inertia: np.ndarray


@dataclass(frozen=True, eq=False)
class RobotModel:
    """Everything the stack knows about the robot (paper §6.1).

    `chain` holds the five movable joints in `joint_names` order, each one's parent being
    the previous one's child; arrays indexed by joint follow that order and the actuated
    joints are the first three. `pendulum_axis` is the unit vector S→C in the pendulum
    frame; `l_h_urdf` is l_H = I/(m l_C) + l_C of the URDF pendulum about the phi1 and phi2
    axes (at zero angles), to be compared with the `l_h` the controllers use.
    """

    urdf_path: Path
    urdf_text: str
    joint_names: tuple[str, ...]
    actuated_names: tuple[str, ...]
    joints: tuple[Joint, ...]
    links: dict
    chain: tuple[Joint, ...]
    manipulator_links: tuple[str, ...]
    g: float
    l_h: float
    m: float
    l_c: float
    l_h_urdf: np.ndarray
    pendulum_axis: np.ndarray
    upper_arm_length: float
    forearm_length: float
    base_position: np.ndarray
    position_lower: np.ndarray
    position_upper: np.ndarray
    effort_limit: np.ndarray
    velocity_limit: np.ndarray
    encoder_resolution: np.ndarray
    transition_clock: float
    measurement_period: float
    h_max_acceleration: float
    q_rest: np.ndarray


def rpy_matrix(rpy) -> np.ndarray:
    """URDF roll-pitch-yaw (fixed axes x, y, z) to a rotation matrix R = Rz Ry Rx."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = (math.cos(r), math.sin(r), math.cos(p), math.sin(p),
                              math.cos(y), math.sin(y))
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def _vector(element, attribute, default):
    text = element.get(attribute) if element is not None else None
    return np.array([float(v) for v in text.split()]) if text else np.array(default, float)


def _parse_joint(element) -> Joint:
    origin = element.find("origin")
    axis = _vector(element.find("axis"), "xyz", [1.0, 0.0, 0.0])
    return Joint(
        name=element.get("name"), type=element.get("type"),
        parent=element.find("parent").get("link"), child=element.find("child").get("link"),
        origin_xyz=_vector(origin, "xyz", [0.0, 0.0, 0.0]),
        origin_rot=rpy_matrix(_vector(origin, "rpy", [0.0, 0.0, 0.0])),
        axis=axis / np.linalg.norm(axis),
    )


def _parse_inertia(element) -> LinkInertia:
    inertial = element.find("inertial")
    if inertial is None:
        return LinkInertia(0.0, np.zeros(3), np.zeros((3, 3)))
    origin = inertial.find("origin")
    i = {k: float(v) for k, v in inertial.find("inertia").attrib.items()}
    tensor = np.array([[i["ixx"], i["ixy"], i["ixz"]],
                       [i["ixy"], i["iyy"], i["iyz"]],
                       [i["ixz"], i["iyz"], i["izz"]]])
    rot = rpy_matrix(_vector(origin, "rpy", [0.0, 0.0, 0.0]))
    return LinkInertia(mass=float(inertial.find("mass").get("value")),
                       com=_vector(origin, "xyz", [0.0, 0.0, 0.0]),
                       inertia=rot @ tensor @ rot.T)


def _chain(joints: dict, names) -> tuple[Joint, ...]:
    chain = tuple(joints[n] for n in names)
    for previous, joint in zip(chain, chain[1:]):
        if joint.parent != previous.child:
            raise ValueError(f"URDF: joint {joint.name} does not follow {previous.name}")
    return chain


def _pendulum_figures(chain, pendulum: LinkInertia):
    # l_H = I_S/(m l_C) about each Cardan axis, in the pendulum frame at zero angles.
    l_c = float(np.linalg.norm(pendulum.com))
    axis_c = pendulum.com / l_c
    phi2 = chain[4]
    axes = (phi2.origin_rot.T @ chain[3].axis, phi2.axis)
    l_h = [(a @ pendulum.inertia @ a + pendulum.mass * l_c ** 2) / (pendulum.mass * l_c)
           for a in axes]
    return l_c, axis_c, np.array(l_h)


def load_robot_model(urdf=None, yaml=None) -> RobotModel:
    """Read the URDF and robot.yaml (defaults: those of twokpi_description) once.

    Raises ValueError if the URDF's movable joints do not form the chain
    theta1 → theta2 → theta3 → phi1 → phi2 → pendulum named in robot.yaml.
    """
    if urdf is None or yaml is None:
        import twokpi_description
        urdf = urdf if urdf is not None else twokpi_description.urdf_path()
        yaml = yaml if yaml is not None else twokpi_description.robot_yaml_path()
    urdf, yaml = Path(urdf), Path(yaml)
    text = urdf.read_text()
    params = _yaml.safe_load(yaml.read_text())
    root = ET.fromstring(text)
    joints = {e.get("name"): e for e in root.findall("joint")}
    parsed = {n: _parse_joint(e) for n, e in joints.items()}
    links = {e.get("name"): _parse_inertia(e) for e in root.findall("link")}
    names = tuple(params["joint_names"])
    actuated = tuple(params["actuated_joints"])
    if names[:len(actuated)] != actuated or len(names) != 5:
        raise ValueError("robot.yaml: expected 5 joints, the actuated ones first")
    chain = _chain(parsed, names)
    pendulum = links[chain[4].child]
    l_c, axis_c, l_h_urdf = _pendulum_figures(chain, pendulum)
    limits = [joints[n].find("limit") for n in actuated]
    return RobotModel(
        urdf_path=urdf, urdf_text=text, joint_names=names, actuated_names=actuated,
        joints=tuple(parsed.values()), links=links, chain=chain,
        manipulator_links=tuple(j.child for j in chain[:3]),
        g=float(params["g"]), l_h=float(params["l_h"]),
        m=pendulum.mass, l_c=l_c, l_h_urdf=l_h_urdf, pendulum_axis=axis_c,
        upper_arm_length=float(np.linalg.norm(chain[2].origin_xyz)),
        forearm_length=float(np.linalg.norm(chain[3].origin_xyz)),
        base_position=chain[0].origin_xyz.copy(),
        position_lower=np.array([float(e.get("lower")) for e in limits]),
        position_upper=np.array([float(e.get("upper")) for e in limits]),
        effort_limit=np.array([float(e.get("effort")) for e in limits]),
        velocity_limit=np.array([float(e.get("velocity")) for e in limits]),
        encoder_resolution=np.array(params["encoder_resolution"], float),
        transition_clock=float(params["transition_clock"]),
        measurement_period=float(params["measurement_period"]),
        h_max_acceleration=float(params["h_max_acceleration"]),
        q_rest=np.array(params["q_rest"], float),
    )
