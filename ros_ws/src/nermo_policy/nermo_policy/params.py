"""Node parameters type-checked here rather than by rclpy (as perception_node does).

Declared with dynamic typing, so a wrong type (`-p gait:=1`, `-p policy:=1`) is one line
naming the parameter and what it must be (a ValueError: the nodes print it and exit 2), not
rclpy's InvalidParameterTypeException traceback; and a whole number is taken for a float
parameter (`-p features_timeout:=5` is 5.0 s).
"""
from __future__ import annotations

import math

from rcl_interfaces.msg import ParameterDescriptor

ANY_TYPE = ParameterDescriptor(dynamic_typing=True)


def checked(name: str, value, default):
    """`value` as the type of `default` (bool, int, float or str); ValueError naming `name` otherwise."""
    number = isinstance(value, (int, float)) and not isinstance(value, bool)
    if isinstance(default, bool):
        if isinstance(value, bool):
            return value
        want = "true or false"
    elif isinstance(default, int):
        if number and math.isfinite(value) and value == int(value):
            return int(value)
        want = "a whole number"
    elif isinstance(default, float):
        if number and math.isfinite(value):
            return float(value)
        want = "a finite number"
    else:
        if isinstance(value, str):
            return value
        want = "a string"
    raise ValueError(f"parameter {name} must be {want}, got {value!r}")


def param(node, name: str, default):
    """Declare parameter `name` (any type) and return its value checked against `default`'s type."""
    node.declare_parameter(name, default, ANY_TYPE)
    return checked(name, node.get_parameter(name).value, default)
