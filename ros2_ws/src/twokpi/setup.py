from setuptools import find_packages, setup

package_name = "twokpi"

# Each node and tool is a console script, so `ros2 run twokpi <name>` works in a full
# ROS install and the same name is on PATH in the project's venv.
console_scripts = {
    "twokpi-sim": "twokpi.nodes.sim:main",
    "twokpi-derivator": "twokpi.nodes.derivator:main",
    "twokpi-joint-controller": "twokpi.nodes.joint_controller:main",
    "twokpi-pendulum-controller": "twokpi.nodes.pendulum_controller:main",
    "twokpi-planner": "twokpi.nodes.planner:main",
    "twokpi-record": "twokpi.cli.record:main",
    "twokpi-replay": "twokpi.cli.replay:main",
    "twokpi-plot": "twokpi.cli.plot:main",
    "twokpi-plan": "twokpi.cli.plan:main",
    "twokpi-swing": "twokpi.cli.swing:main",
    "twokpi-bag-recover": "twokpi.cli.bag_recover:main",
    "twokpi-view": "twokpi.nodes.view:main",
    "twokpi-sweep": "twokpi.cli.sweep:main",
}

# The control laws, found by name the same way as a user's (core/plugins.py,
# docs/extending.md), and the pytest plugin of the users' tests (twokpi/testing.py).
plugin_entry_points = {
    "twokpi.pendulum_laws": ["paper = twokpi.core.pendulum_control:PendulumController"],
    "twokpi.velocity_loops": ["paper = twokpi.core.joint_control:JointVelocityController",
                              "robust = twokpi.core.joint_control:RobustVelocityController"],
    "pytest11": ["twokpi = twokpi.testing"],
}

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="twokpi developers",
    maintainer_email="twokpi@example.org",
    description="The 2kpi juggling robot stack (paper: 2kpi, the juggling robot).",
    license="BSD-3-Clause",
    entry_points={"console_scripts": [f"{k} = {v}" for k, v in console_scripts.items()],
                  **plugin_entry_points},
)
