"""Command-line entry points. Importing this package applies the project's DDS defaults."""

from twokpi.rosenv import apply_ros_defaults

apply_ros_defaults()
