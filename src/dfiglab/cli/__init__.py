"""Command-line interface: ``dfiglab <command> ...``.

Each command lives in its own module ``dfiglab.cli.<name>`` with ``register(subparsers)``
(which adds the sub-parser and sets ``func``); ``main`` stays thin. A command's function
takes the parsed arguments and returns the exit status: 0 ok, 1 failure, 2 bad input or
no operating point.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from dfiglab import __version__

__all__ = ["main", "COMMANDS"]

COMMANDS: tuple[str, ...] = ("analyze", "figure", "reproduce", "simulate", "scan",
                             "sweep", "map", "boundary")
"""Command modules, in the order ``dfiglab --help`` lists them."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="dfiglab",
        description="DFIG + RSC + PLL on a weak grid: impedance model, stability, "
                    "reshaping (Xiong et al.), time-domain simulation and scans.")
    parser.add_argument("--version", action="version", version=f"dfiglab {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(f"dfiglab.cli.{name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    return int(args.func(args) or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
