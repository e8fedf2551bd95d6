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


def help_asked(args, node: str, doc: str | None, parameters: dict | None = None) -> bool:
    """True after printing the node's help on stdout if `-h`/`--help` comes before `--ros-args`
    (rclpy would ignore it and start the node). The help is the node module's docstring, then
    `parameters` (name: default) when the node keeps them in one table, then the ROS arguments."""
    argv = list(sys.argv if args is None else args)
    own = argv[1:argv.index("--ros-args")] if "--ros-args" in argv else argv[1:]
    if not any(a in ("-h", "--help") for a in own):
        return False
    text = [f"usage: {node} [--ros-args -p NAME:=VALUE ...]", "", (doc or "").strip()]
    if parameters:
        text += ["", "parameters (default):"] + [f"  {k} ({v!r})" for k, v in parameters.items()]
    text += ["", ROS_ARGS_HELP]
    print("\n".join(text))
    return True
