"""`./nermo`: the project's command line (a stand-in for the `ros2` CLI on machines without it).

Each verb is a module in nermo_cli/commands/ with HELP (one line), register(parser)
and run(args) -> int exit code. New verbs only add a module.
"""


class CliError(Exception):
    """A user error: printed as one line by the dispatcher, exit code 2."""
