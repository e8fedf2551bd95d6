"""Node parameter values checked against their default's type: the one rule of every node that
declares its parameters with dynamic typing (so `-p rate_hz:=100` is taken for a float, and a
wrong type is one line naming the parameter, not rclpy's traceback). Plain Python, no rclpy.
"""
from __future__ import annotations

import math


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
