"""``dfiglab map FILE --out PNG``: stability map of a sweep file (one panel per value of
``--by``, default the reshaping mode), and with ``--table`` the Table II view (paper vs
dfiglab vs difference, Markdown or CSV). An existing output file is refused unless
``--force``."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from dfiglab.cli.common import fail, print_json
from dfiglab.io.atomic import atomic_write_text

__all__ = ["register", "run", "default_axes"]

_IMAGE_SUFFIXES = (".png", ".pdf", ".svg")
_TABLE_SUFFIXES = (".md", ".csv")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("map", help="stability map / Table II view of a sweep file",
                       description=__doc__)
    p.add_argument("file", metavar="FILE", help="sweep results (dfiglab sweep --out)")
    p.add_argument("--out", default=None, metavar="PNG", help="map image (png, pdf, svg)")
    p.add_argument("--x", default=None, metavar="KEY", help="x-axis parameter (dotted key)")
    p.add_argument("--y", default=None, metavar="KEY", help="y-axis parameter (dotted key)")
    p.add_argument("--color", default="margin_deg", metavar="COLUMN",
                   help="colour column (default margin_deg = 180 deg - phase difference)")
    p.add_argument("--by", default="reshaping.mode", metavar="COLUMN",
                   help="one panel per value of this column (default reshaping.mode)")
    p.add_argument("--table", default=None, metavar="PATH",
                   help="write the Table II comparison (.md or .csv)")
    p.add_argument("--force", action="store_true", help="replace existing output files")
    p.add_argument("--json", action="store_true", help="print a JSON summary")
    p.set_defaults(func=run)


def default_axes(keys: list[str]) -> tuple[str, str]:
    """K_pPLL over SCR if both were swept, else the first two swept numeric keys."""
    if "grid.scr" in keys and "pll.kp_pu" in keys:
        return "grid.scr", "pll.kp_pu"
    if len(keys) < 2:
        raise ValueError(f"the sweep varies {len(keys)} numeric parameter(s); a map needs "
                         f"two (give --x and --y)")
    return keys[0], keys[1]


def _check_output(flag: str, value: str, suffixes: tuple[str, ...], force: bool) -> str | None:
    """Why ``value`` cannot be written (None if it can)."""
    path = Path(value)
    if not value.strip():
        return f"{flag}: give a file name"
    if path.suffix.lower() not in suffixes:
        return f"{flag}: {value!r} must end in {', '.join(suffixes)}"
    if len(os.fsencode(path.name)) > 255:
        return f"{flag}: file name longer than 255 bytes"
    if path.is_dir():
        return f"{flag}: {value!r} is a directory"
    if not path.parent.is_dir() and str(path.parent) not in ("", "."):
        return f"{flag}: folder {str(path.parent)!r} does not exist"
    if path.exists() and not force:
        return f"{flag}: {value!r} exists; pass --force to replace it"
    return None


def run(args: argparse.Namespace) -> int:
    from dfiglab.io.parquet import read_sweep
    from dfiglab.params import ParameterError, case_from_dict

    if args.out is None and args.table is None:
        return fail("give --out PNG and/or --table PATH", args.json)
    for flag, value, suffixes in (("--out", args.out, _IMAGE_SUFFIXES),
                                  ("--table", args.table, _TABLE_SUFFIXES)):
        if value is not None:
            why = _check_output(flag, value, suffixes, args.force)
            if why:
                return fail(why, args.json)
    try:
        table, meta = read_sweep(args.file)
    except FileNotFoundError as exc:
        return fail(str(exc), args.json)
    except (OSError, ValueError) as exc:
        return fail(f"{args.file}: {exc}", args.json)
    result: dict = {"file": args.file, "rows": table.num_rows, "n_points": meta.n_points}
    axes = [a.get("key") for a in meta.spec["axes"] if isinstance(a, dict) and (
        "values" not in a or all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                 for v in a["values"]))]
    if args.by not in table.column_names:
        return fail(f"--by: {args.by!r} is not a column of {args.file} (e.g. reshaping.mode, "
                    f"status, or a swept key: {', '.join(map(str, axes)) or 'none'})", args.json)
    if args.out is not None:
        from dfiglab.plots.maps import stability_map_figure
        try:
            dx, dy = default_axes(axes) if (args.x is None or args.y is None) else (None, None)
            x, y = args.x or dx, args.y or dy
            for flag, k in (("--x", x), ("--y", y), ("--color", args.color)):
                if k not in table.column_names:
                    raise ValueError(f"{flag}: {k!r} is not a column of {args.file}")
            fig = stability_map_figure(table, x=x, y=y, color=args.color, by=args.by)
            fig.savefig(args.out, dpi=120)
        except (ValueError, KeyError, TypeError) as exc:
            return fail(str(exc).strip("'\""), args.json)
        except OSError as exc:
            return fail(f"--out: {args.out}: {exc.strerror or exc}", args.json)
        result.update(map=args.out, x=x, y=y)
    if args.table is not None:
        from dfiglab.published import compare_sweep_rows
        from dfiglab.tables import table_view_csv, table_view_markdown
        try:
            base = case_from_dict(meta.spec["base"])
        except (ParameterError, KeyError, TypeError, AttributeError) as exc:
            return fail(f"{args.file}: damaged base case in the metadata ({exc})", args.json)
        rows = compare_sweep_rows(table.to_pylist(), base)
        matched = [r for r in rows if r["status"] != "not in sweep"]
        if not matched:
            return fail(f"no row of {args.file} matches a Table II row", args.json)
        path = Path(args.table)
        text = table_view_csv(rows) if path.suffix.lower() == ".csv" else table_view_markdown(rows)
        try:
            atomic_write_text(path, text)
        except OSError as exc:
            return fail(f"--table: {args.table}: {exc.strerror or exc}", args.json)
        result.update(table=str(path), table_rows_matched=len(matched),
                      table_rows=len(rows))
    if args.json:
        print_json(result)
    else:
        for k in ("map", "table"):
            if k in result:
                print(f"wrote {result[k]}")
    return 0
