"""Dispatch `./nermo VERB ...` to nermo_cli.commands.VERB."""
from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

from nermo_cli import CliError, commands


def build_parser() -> tuple[argparse.ArgumentParser, dict]:
    parser = argparse.ArgumentParser(
        prog="nermo",
        description="NeRmo learning-locomotion stack: run nodes, simulate, train, evaluate.")
    sub = parser.add_subparsers(dest="verb", metavar="VERB")
    modules = {}
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"nermo_cli.commands.{info.name}")
        verb = getattr(module, "VERB", info.name)
        p = sub.add_parser(verb, help=module.HELP, description=module.HELP)
        module.register(p)
        modules[verb] = module
    return parser, modules


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser, modules = build_parser()
    # `run` passes everything after PKG EXECUTABLE through untouched, as `ros2 run` does.
    if argv and argv[0] == "run":
        args = modules["run"].parse(argv[1:])
    else:
        args = parser.parse_args(argv)
    if not args.verb:
        parser.print_help()
        return 0
    try:
        return int(modules[args.verb].run(args) or 0)
    except CliError as exc:
        print(f"nermo {args.verb}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:     # `./nermo replay BAG | head`: the reader left; say nothing more
        import os
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())   # no second error at exit's flush
        return 141              # as a process ended by SIGPIPE


if __name__ == "__main__":
    sys.exit(main())
