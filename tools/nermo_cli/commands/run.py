"""`nermo run PKG EXECUTABLE [args ...]`: start one node exactly as `ros2 run` would."""
from __future__ import annotations

import argparse
import ctypes
import os
import signal
import sys
from pathlib import Path

from nermo_cli import CliError

HELP = "run an executable of an installed package, as `ros2 run PKG EXECUTABLE [--ros-args ...]`"


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("package")
    p.add_argument("executable")
    p.add_argument("arguments", nargs=argparse.REMAINDER, help="passed to the executable (e.g. --ros-args -p seed:=3)")


def parse(argv: list[str]) -> argparse.Namespace:
    if argv and argv[0] in ("-h", "--help"):
        print("usage: nermo run PACKAGE EXECUTABLE [arguments ...]\n\n" + HELP)
        raise SystemExit(0)
    if len(argv) < 2:
        print("nermo run: error: need PACKAGE and EXECUTABLE; packages with executables: "
              + ", ".join(sorted(packages_with_executables())), file=sys.stderr)
        raise SystemExit(2)
    return argparse.Namespace(verb="run", package=argv[0], executable=argv[1], arguments=argv[2:])


def _executables(prefix: str, package: str) -> dict[str, Path]:
    lib = Path(prefix) / "lib" / package
    if not lib.is_dir():
        return {}
    return {f.name: f for f in sorted(lib.iterdir()) if f.is_file() and os.access(f, os.X_OK)}


def packages_with_executables() -> dict[str, str]:
    from ament_index_python.packages import get_packages_with_prefixes
    return {pkg: prefix for pkg, prefix in get_packages_with_prefixes().items() if _executables(prefix, pkg)}


def find_executable(package: str, executable: str) -> Path:
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix
    try:
        prefix = get_package_prefix(package)
    except PackageNotFoundError:
        raise CliError(f"package '{package}' not found; packages with executables: "
                       + ", ".join(sorted(packages_with_executables()))) from None
    exes = _executables(prefix, package)
    if executable not in exes:
        known = ", ".join(exes) if exes else "none"
        raise CliError(f"no executable '{executable}' in package '{package}'; its executables: {known}")
    return exes[executable]


# set by nermo_cli.launcher to its own pid: the node is to end when the launcher does
PARENT_PID_ENV = "NERMO_PARENT_PID"
PR_SET_PDEATHSIG = 1                # <linux/prctl.h>


def die_with_parent(environ=os.environ) -> bool:
    """If the environment names this process's launcher, ask Linux to send SIGTERM when the
    launcher dies (PR_SET_PDEATHSIG, kept across exec), so a SIGKILLed `nermo up` orphans no
    node. Set here, in the child, not by a `preexec_fn` in the launcher, which Python documents
    as unsafe while threads run. The variable is removed, so the node's own children are not
    tied to it. Returns whether the tie is in place."""
    want = environ.pop(PARENT_PID_ENV, None)
    if not want or not sys.platform.startswith("linux"):
        return False
    try:
        parent = int(want)
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0) != 0:
            return False
    except (ValueError, OSError, AttributeError):
        return False
    if os.getppid() != parent:      # the launcher died before the tie was made
        os.kill(os.getpid(), signal.SIGTERM)
    return True


def run(args: argparse.Namespace) -> int:
    path = find_executable(args.package, args.executable)
    die_with_parent()
    os.execv(str(path), [str(path), *args.arguments])
    return 0  # not reached
