"""Start-up of the 2kπ node graph: the parameters file, the graph script and the demo."""

from pathlib import Path


def params_file() -> Path:
    """The graph's parameters YAML (source tree when editable, else the share folder)."""
    here = Path(__file__).resolve().parent.parent / "config" / "twokpi.yaml"
    if here.exists():
        return here
    from ament_index_python.packages import get_package_share_directory

    return Path(get_package_share_directory("twokpi_bringup")) / "config" / "twokpi.yaml"
