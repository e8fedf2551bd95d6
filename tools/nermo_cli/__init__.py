"""`./nermo`: the project's command line (a stand-in for the `ros2` CLI on machines without it).

Each verb is a module in nermo_cli/commands/ with HELP (one line), register(parser)
and run(args) -> int exit code. New verbs only add a module.
"""
import math


class CliError(Exception):
    """A user error: printed as one line by the dispatcher, exit code 2."""


def check_number(option: str, value, low=0, *, above: bool = False, note: str = ""):
    """`value` if it is a finite number >= low (> low with `above`), else a CliError naming the
    option (argparse's float() accepts nan and inf, which no comparison below would stop)."""
    if not (math.isfinite(value) and (value > low if above else value >= low)):
        raise CliError(f"{option} must be {'>' if above else '>='} {low:g}{note}, got {value}")
    return value
