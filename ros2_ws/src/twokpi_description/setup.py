from glob import glob

from setuptools import find_packages, setup

package_name = "twokpi_description"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/urdf", glob("urdf/*.urdf")),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="twokpi developers",
    maintainer_email="twokpi@example.org",
    description="URDF and robot parameters of the 2kpi juggling robot.",
    license="BSD-3-Clause",
)
