"""``dfiglab map FILE --out PNG``: stability map of a sweep file (one panel per reshaping
mode), and with ``--table`` the Table II view (paper vs dfiglab vs difference)."""

from __future__ import annotations

import argparse
from pathlib import Path

from dfiglab.cli.common import fail, print_json

__all__ = ["register", "run", "default_axes"]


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


def run(args: argparse.Namespace) -> int:
    from dfiglab.io.parquet import read_sweep
    from dfiglab.params import case_from_dict
    from dfiglab.sweeps import compare_published

    if args.out is None and args.table is None:
        return fail("give --out PNG and/or --table PATH", args.json)
    try:
        table, meta = read_sweep(args.file)
    except (FileNotFoundError, OSError, ValueError) as exc:
        return fail(str(exc), args.json)
    result: dict = {"file": args.file, "rows": table.num_rows, "n_points": meta.n_points}
    axes = [a["key"] for a in meta.spec["axes"] if "values" not in a
            or all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in a["values"])]
    if args.out is not None:
        from dfiglab.plots.maps import stability_map_figure
        try:
            dx, dy = default_axes(axes) if (args.x is None or args.y is None) else (None, None)
            x, y = args.x or dx, args.y or dy
            for k in (x, y, args.color):
                if k not in table.column_names:
                    raise ValueError(f"--x/--y/--color: {k!r} is not a column of {args.file}")
            fig = stability_map_figure(table, x=x, y=y, color=args.color, by=args.by)
            fig.savefig(args.out, dpi=120)
        except (ValueError, KeyError) as exc:
            return fail(str(exc).strip("'\""), args.json)
        result.update(map=args.out, x=x, y=y)
    if args.table is not None:
        from dfiglab.plots.maps import table_view_csv, table_view_markdown
        base = case_from_dict(meta.spec["base"])
        rows = compare_published(table.to_pylist(), base)
        matched = [r for r in rows if r["status"] != "not in sweep"]
        if not matched:
            return fail(f"no row of {args.file} matches a Table II row", args.json)
        path = Path(args.table)
        text = table_view_csv(rows) if path.suffix == ".csv" else table_view_markdown(rows)
        path.write_text(text)
        result.update(table=str(path), table_rows_matched=len(matched),
                      table_rows=len(rows))
    if args.json:
        print_json(result)
    else:
        for k in ("map", "table"):
            if k in result:
                print(f"wrote {result[k]}")
    return 0
