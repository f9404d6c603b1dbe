"""Thin rclpy wrappers around the pure modules of `twokpi.core` and `twokpi.sim`.

Importing this package applies the project's DDS defaults (discovery on loopback unless
the user chose otherwise) before any node creates an rclpy context.
"""

from twokpi.rosenv import apply_ros_defaults

apply_ros_defaults()
