"""Node parameters type-checked by nermo_topics.params.checked (the rule perception_node uses
too) rather than by rclpy.

Declared with dynamic typing, so a wrong type (`-p gait:=1`, `-p policy:=1`) is one line
naming the parameter and what it must be (a ValueError: the nodes print it and exit 2), not
rclpy's InvalidParameterTypeException traceback; and a whole number is taken for a float
parameter (`-p features_timeout:=5` is 5.0 s).
"""
from __future__ import annotations

from rcl_interfaces.msg import ParameterDescriptor

from nermo_topics.params import checked

ANY_TYPE = ParameterDescriptor(dynamic_typing=True)


def param(node, name: str, default):
    """Declare parameter `name` (any type) and return its value checked against `default`'s type."""
    node.declare_parameter(name, default, ANY_TYPE)
    return checked(name, node.get_parameter(name).value, default)
