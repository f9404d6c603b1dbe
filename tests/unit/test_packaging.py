"""The ament_python packages as a full ROS install sees them, and as `make setup` does.

- every third-party or ROS module a package's code imports is declared in its
  package.xml, by its rosdep key;
- setup.cfg puts the console scripts in lib/<package> (where `ros2 run` looks), while
  the editable install of `make setup` still puts them on the venv's bin.
"""

import ast
import configparser
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[2] / "ros2_ws" / "src"
PACKAGES = ("twokpi", "twokpi_bringup", "twokpi_description")

#: Python module -> rosdep key (ROS packages are their own key; pip ones end in -pip).
ROSDEP = {
    **{m: m for m in ("rclpy", "std_msgs", "std_srvs", "sensor_msgs", "geometry_msgs",
                      "diagnostic_msgs", "rcl_interfaces", "rosgraph_msgs", "builtin_interfaces",
                      "tf2_msgs", "twokpi", "twokpi_interfaces", "twokpi_description",
                      "ament_index_python", "launch", "launch_ros")},
    "numpy": "python3-numpy", "scipy": "python3-scipy", "yaml": "python3-yaml",
    "matplotlib": "python3-matplotlib", "zstandard": "python3-zstandard",
    "mcap": "python3-mcap-pip", "mcap_ros2": "python3-mcap-ros2-support-pip",
    "pybullet": "python3-pybullet-pip", "foxglove": "python3-foxglove-sdk-pip",
    "dask": "python3-dask-pip", "distributed": "python3-distributed-pip",
    "websockets": "python3-websockets", "pytest": "python3-pytest",
}
def imported_modules(package: str) -> dict[str, str]:
    """Top-level module -> a file importing it, over the package's code (not setup.py)."""
    root = SRC / package
    found: dict[str, str] = {}
    for path in sorted(root.rglob("*.py")):
        if path.name == "setup.py":
            continue
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                names = [node.module]
            else:
                continue
            for name in names:
                found.setdefault(name.split(".")[0], str(path.relative_to(root)))
    return {m: f for m, f in found.items()
            if m not in sys.stdlib_module_names and m != package}


def declared(package: str) -> set[str]:
    root = ET.parse(SRC / package / "package.xml").getroot()
    return {e.text for tag in ("depend", "exec_depend") for e in root.iter(tag)}


@pytest.mark.parametrize("package", PACKAGES)
def test_every_import_is_declared_in_package_xml(package):
    deps = declared(package)
    for module, where in imported_modules(package).items():
        assert module in ROSDEP, f"{where} imports {module}: add its rosdep key to ROSDEP"
        assert ROSDEP[module] in deps, f"{where} imports {module}: {package}/package.xml " \
                                       f"needs <exec_depend>{ROSDEP[module]}</exec_depend>"


def test_the_scan_sees_the_imports():
    modules = imported_modules("twokpi")
    assert {"rclpy", "numpy", "foxglove", "mcap_ros2"} <= set(modules)
    assert "launch_ros" in imported_modules("twokpi_bringup")  # from the launch file


def _console_scripts(package: str) -> list[str]:
    text = (SRC / package / "setup.py").read_text()
    return re.findall(r'"(twokpi-[a-z-]+)(?:": | = )', text)


@pytest.mark.parametrize("package", PACKAGES)
def test_setup_cfg_installs_scripts_where_ros2_run_looks(package):
    cfg = configparser.ConfigParser()
    assert cfg.read(SRC / package / "setup.cfg")
    assert cfg["develop"]["script_dir"] == f"$base/lib/{package}"
    assert cfg["install"]["install_scripts"] == f"$base/lib/{package}"


def test_make_setup_puts_every_console_script_on_the_venv_bin():
    scripts = _console_scripts("twokpi") + _console_scripts("twokpi_bringup")
    assert {"twokpi-sim", "twokpi-view", "twokpi-graph"} <= set(scripts)
    bin_dir = Path(sys.executable).parent
    missing = [s for s in scripts if not (bin_dir / s).is_file()]
    assert not missing, f"not in {bin_dir} (run make setup): {missing}"
