"""A node's first step, `rclpy.init(args)`, with bad ROS arguments as one line instead of rcl's
traceback (`--ros-args --badflag`, `-p name` without `:=value`). rclpy is imported only when called."""
from __future__ import annotations

import sys

ROS_ARGS_HELP = "after --ros-args: -p NAME:=VALUE, -r FROM:=TO, --log-level LEVEL, --params-file FILE"


def init_rclpy(args, node: str) -> bool:
    """rclpy.init(args=args); False after printing `node: error: ...` on stderr if rcl refuses them."""
    import rclpy
    try:
        rclpy.init(args=args)
    except RuntimeError as exc:         # rclpy's UnknownROSArgsError and RCLError both are
        text = (str(exc).strip().splitlines() or [type(exc).__name__])[0].split(", at /")[0]
        if type(exc).__name__ == "UnknownROSArgsError":
            text = f"unknown ROS arguments {text}"
        print(f"{node}: error: {text} ({ROS_ARGS_HELP})", file=sys.stderr)
        return False
    return True
