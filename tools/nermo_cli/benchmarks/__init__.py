"""Benchmarks: each module has run() that prints its figures (ratios against a baseline run in the same process)."""


def script_args(module: str, doc: str, argv=None, baseline: bool = False):
    """The options of `python -m nermo_cli.benchmarks.MODULE` (--quick; --baseline where it has one),
    parsed, so that --help prints the docstring instead of starting a run."""
    import argparse
    p = argparse.ArgumentParser(prog=f"python -m nermo_cli.benchmarks.{module}", description=doc,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--quick", action="store_true", help="shorter runs, rougher figures")
    if baseline:
        p.add_argument("--baseline", action="store_true", help="the open-loop trot's progress and reward per stride instead")
    return p.parse_args(argv)
