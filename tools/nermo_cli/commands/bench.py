"""`nermo bench [NAME] [--quick]`: run the benchmarks (all, or one) and print their figures.

Each benchmark is a module nermo_cli/benchmarks/NAME.py with run(quick=False) -> int;
adding one only adds a module. Figures are ratios against baselines run in the same
process, printed, never asserted.
"""
from __future__ import annotations

import argparse
import importlib
import pkgutil

from nermo_cli import CliError

HELP = "run the benchmarks (all or one by name) and print their figures"


def available() -> list[str]:
    from nermo_cli import benchmarks
    return sorted(m.name for m in pkgutil.iter_modules(benchmarks.__path__) if not m.name.startswith("_"))


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("name", nargs="?", help="one benchmark (default: all); see the list with --list")
    p.add_argument("--quick", action="store_true", help="shorter runs, rougher figures")
    p.add_argument("--list", action="store_true", help="list the benchmarks")


def run(args: argparse.Namespace) -> int:
    names = available()
    if args.list:
        print("\n".join(names))
        return 0
    if args.name is not None and args.name not in names:
        raise CliError(f"no benchmark {args.name!r}; benchmarks: {', '.join(names)}")
    rc = 0
    for name in ([args.name] if args.name else names):
        module = importlib.import_module(f"nermo_cli.benchmarks.{name}")
        rc = max(rc, int(module.run(quick=args.quick) or 0))
    return rc
