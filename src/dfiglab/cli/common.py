"""Argument helpers shared by the commands: case selection, ``--set`` overrides, output
directories that never overwrite a user's results silently, JSON printing."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from dfiglab.io.jsonable import to_jsonable
from dfiglab.params import Case, ParameterError, load_case, parse_override

__all__ = ["add_case_arguments", "add_out_dir_arguments", "case_from_args", "prepare_out_dir", "print_json",
           "to_jsonable", "fail"]


def add_case_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--case", default=None, metavar="FILE",
                   help="case TOML file (default: the built-in paper case)")
    p.add_argument("--set", dest="overrides", action="append", default=[],
                   metavar="KEY=VALUE", help="override a parameter, e.g. --set pll.kp_pu=2.57")


def add_out_dir_arguments(p: argparse.ArgumentParser) -> None:
    """``--out DIR`` (required) and ``--force`` for commands that write a result directory."""
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument("--force", action="store_true", help="overwrite dfiglab files in DIR")


def case_from_args(args: argparse.Namespace) -> Case:
    """The case named by ``--case`` with every ``--set`` applied (raises ParameterError)."""
    overrides = dict(parse_override(t) for t in args.overrides)
    return load_case(args.case, overrides)


def prepare_out_dir(path: str | Path, force: bool = False, marker: str | None = None) -> Path:
    """Create ``path``; refuse a non-empty directory unless ``force`` (never lose results)."""
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise ParameterError(f"--out {str(out)!r} exists and is not a directory")
    if out.is_dir() and any(out.iterdir()) and not force:
        if marker is None or not (out / marker).exists():
            raise ParameterError(f"--out {str(out)!r} is not empty; choose another directory "
                                 f"or pass --force to overwrite dfiglab's files in it")
    out.mkdir(parents=True, exist_ok=True)
    return out


def print_json(obj: Any) -> None:
    json.dump(to_jsonable(obj), sys.stdout, indent=2)
    sys.stdout.write("\n")


def fail(message: str, as_json: bool = False, status: int = 2) -> int:
    """Print a one-line error (as JSON too with --json) and return the exit status."""
    if as_json:
        print_json({"error": message})
    print(f"dfiglab: error: {message}", file=sys.stderr)
    return status
