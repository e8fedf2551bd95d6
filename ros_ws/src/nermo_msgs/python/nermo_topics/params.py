"""Node parameter values checked against their default's type: the one rule of every node that
declares its parameters with dynamic typing (so `-p rate_hz:=100` is taken for a float, and a
wrong type is one line naming the parameter, not rclpy's traceback). `checked` is plain Python;
`param` declares on a node (rcl_interfaces imported only then).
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


def param(node, name: str, default):
    """Declare parameter `name` on `node` with dynamic typing and return its value checked against
    `default`'s type (ValueError naming the parameter, for the node's main to print and exit 2)."""
    from rcl_interfaces.msg import ParameterDescriptor
    node.declare_parameter(name, default, ParameterDescriptor(dynamic_typing=True))
    return checked(name, node.get_parameter(name).value, default)


def checked_names(name: str, value) -> list:
    """A string-array parameter (e.g. wait_for_nodes) as a list of str; ValueError naming `name` otherwise."""
    if isinstance(value, (list, tuple)) and all(isinstance(v, str) for v in value):
        return list(value)
    raise ValueError(f"parameter {name} must be a list of node names, e.g. [perception_node], got {value!r}")


def unknown_parameters(node) -> list:
    """The parameters given to `node` (`-p NAME:=VALUE`, a --params-file) that it never declared,
    sorted: rclpy ignores them silently, so a misspelt `-p real_time_factr:=2` would run at the
    default. Call after the node has declared all of its parameters."""
    given = getattr(node, "_parameter_overrides", {})     # rclpy's parsed overrides for this node
    return sorted(name for name in given if not node.has_parameter(name))


def warn_unknown_parameters(node) -> list:
    """Log one warning naming the unknown parameters (with the closest declared name where one is
    close) and the node's parameters; return the unknown names. A warning, not an error: a params
    file's `/**:` section may hold parameters meant for other nodes."""
    import difflib
    unknown = unknown_parameters(node)
    if unknown:
        declared = sorted(node.list_parameters([], 0).names)
        hints = []
        for name in unknown:
            close = difflib.get_close_matches(name, declared, n=1)
            hints.append(f"{name} (did you mean {close[0]}?)" if close else name)
        node.get_logger().warning(f"unknown parameter{'s' if len(unknown) > 1 else ''} {', '.join(hints)} "
                                  f"ignored; {node.get_name()}'s parameters are {', '.join(declared)}")
    return unknown
