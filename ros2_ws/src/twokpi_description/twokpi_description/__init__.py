"""Where the 2kπ robot's URDF and parameter file are (source tree first, then ament)."""

from pathlib import Path

_PACKAGE = "twokpi_description"
_SOURCE_ROOT = Path(__file__).resolve().parent.parent


def _resolve(relative: str) -> Path:
    # An editable install or a source checkout keeps the files next to the module;
    # a regular install puts them in the package's ament share directory.
    candidate = _SOURCE_ROOT / relative
    if candidate.is_file():
        return candidate
    from ament_index_python.packages import get_package_share_directory
    return Path(get_package_share_directory(_PACKAGE)) / relative


def urdf_path() -> Path:
    """Path of urdf/twokpi.urdf (geometry, inertia and limits, paper §6.1)."""
    return _resolve("urdf/twokpi.urdf")


def robot_yaml_path() -> Path:
    """Path of config/robot.yaml (encoders, clocks, g, l_H, rest pose, paper §6.1)."""
    return _resolve("config/robot.yaml")
