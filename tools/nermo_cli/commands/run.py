"""`nermo run PKG EXECUTABLE [args ...]`: start one node exactly as `ros2 run` would."""
from __future__ import annotations

import argparse
import os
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


def run(args: argparse.Namespace) -> int:
    path = find_executable(args.package, args.executable)
    os.execv(str(path), [str(path), *args.arguments])
    return 0  # not reached
