"""`./nermo`: the project's command line (a stand-in for the `ros2` CLI on machines without it).

Each verb is a module in nermo_cli/commands/ with HELP (one line), register(parser)
and run(args) -> int exit code. New verbs only add a module.
"""
import math


FIGURE_SUFFIXES = (".png", ".pdf", ".svg", ".eps", ".ps", ".jpg", ".jpeg", ".tif", ".tiff", ".webp")  # matplotlib's savefig


class CliError(Exception):
    """A user error: printed as one line by the dispatcher, exit code 2."""


def check_number(option: str, value, low=0, *, above: bool = False, note: str = ""):
    """`value` if it is a finite number >= low (> low with `above`), else a CliError naming the
    option (argparse's float() accepts nan and inf, which no comparison below would stop)."""
    if not (math.isfinite(value) and (value > low if above else value >= low)):
        raise CliError(f"{option} must be {'>' if above else '>='} {low:g}{note}, got {value}")
    return value


def check_seed(option: str, value: int) -> int:
    """A reset or training seed: numpy takes only whole numbers >= 0."""
    if value < 0:
        raise CliError(f"{option} must be >= 0 (numpy seeds are non-negative), got {value}")
    return value


def check_terrain(spec: str, option: str = "--terrain"):
    """The TerrainSpec of `spec`, with its family's task file read (the reward and the episode
    rules every verb that runs an episode needs), else a CliError: a bad spec, or a new family
    whose config/tasks/<family>.yaml is missing or broken, is one line before the work."""
    from nermo_policy.reward import RewardTask, TaskFileError
    from nermo_sim.terrain import TerrainSpecError, parse_terrain
    try:
        terrain = parse_terrain(spec)
    except TerrainSpecError as exc:
        raise CliError(str(exc)) from None
    try:
        RewardTask.for_terrain(terrain.name)
    except TaskFileError as exc:
        raise CliError(f"{option} {spec}: {exc}") from None
    return terrain


def _nearest_existing(path):
    from pathlib import Path
    p = Path(path).absolute()
    while not p.exists():
        p = p.parent
    return p


def _writable_dir(d) -> str | None:
    """None if a file can be created in directory `d`, else why not (root passes os.access
    everywhere, and /proc refuses files whatever the mode bits say: so try it)."""
    import tempfile
    try:
        with tempfile.TemporaryFile(dir=d):
            pass
    except OSError as exc:
        return exc.strerror or str(exc)
    return None


def check_output(option: str, path, *, directory: bool = False, suffixes: tuple = ()) -> None:
    """CliError unless `path` can be written as a file (or, with `directory`, made a directory):
    not a directory (a file), no file on the way, an existing ancestor that takes new files; checked
    before the work whose result it receives, so that nothing is lost at the end. Creates nothing."""
    from pathlib import Path
    p = Path(path)
    if not str(path):
        raise CliError(f"{option}: empty path")
    if suffixes and p.suffix.lower() not in suffixes:
        raise CliError(f"{option} {path}: the name must end in {' or '.join(suffixes)}")
    try:
        _check_output(option, p, directory)
    except OSError as exc:          # e.g. a parent this user may not look into (EACCES)
        raise CliError(f"{option} {path}: {exc.strerror or exc}") from None


def _check_output(option: str, p, directory: bool) -> None:
    import os
    path = p
    if directory:
        if p.exists() and not p.is_dir():
            raise CliError(f"{option} {path}: a file of that name exists; give a directory")
    elif p.is_dir():
        raise CliError(f"{option} {path}: is a directory; give a file name")
    elif p.exists() and not os.access(p, os.W_OK):
        raise CliError(f"{option} {path}: the file exists and may not be written")
    ancestor = _nearest_existing(p if directory else p.parent)
    if not ancestor.is_dir():
        raise CliError(f"{option} {path}: {ancestor} is a file, not a directory")
    why = _writable_dir(ancestor)
    if why:
        raise CliError(f"{option} {path}: cannot write in {ancestor} ({why})")
