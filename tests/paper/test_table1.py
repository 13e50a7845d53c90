"""Table I of the paper: the built-in case holds the published parameters.

The expected values are parsed from the paper's printed text in ``table1.csv`` (copied from
the paper with its source per row), never typed from dfiglab's defaults.
"""

import csv
import math
import re
from pathlib import Path

import pytest

from dfiglab.params import PAPER_CASE, case_to_dict

ROWS = list(csv.DictReader(ln for ln in (Path(__file__).with_name("table1.csv")).read_text().splitlines()
                           if not ln.startswith("#")))
SCALE = {"V": 1.0, "MW": 1e6, "Hz": 1.0, "ms": 1e-3, "": 1.0, "p.u.": 1.0}


def parse_printed(text: str) -> float:
    """The value of a printed cell in SI units: the parenthesised value when there is one
    ("1.1 p.u. (55 Hz)" -> 55), "2*pi*1 rad/s" -> 1 Hz, else the leading number."""
    m = re.search(r"\(\s*([\d.]+)\s*(V|MW|Hz)\s*\)", text)
    if m:
        return float(m[1]) * SCALE[m[2]]
    m = re.fullmatch(r"2\*pi\*([\d.]+) rad/s", text)
    if m:
        return float(m[1])                      # omega = 2 pi f: f in Hz
    m = re.search(r"([\d.]+)\s*(ms|p\.u\.|)\s*$", text)
    return float(m[1]) * SCALE[m[2]]


def test_parser_reads_the_printed_forms():
    assert parse_printed("1 p.u.( 690 V)") == 690.0
    assert parse_printed("1 p.u. (1.5 MW)") == 1.5e6
    assert parse_printed("0.1 ms") == pytest.approx(1e-4)
    assert parse_printed("2*pi*1 rad/s") == 1.0
    assert parse_printed("SCR = 2") == 2.0


@pytest.mark.parametrize("row", ROWS, ids=[r["symbol"] for r in ROWS])
def test_table1_values_built_in(row):
    section, field = row["key"].split(".")
    built_in = case_to_dict(PAPER_CASE)[section][field]
    assert math.isclose(float(built_in), parse_printed(row["printed"]), rel_tol=1e-12), row["parameter"]


def test_every_table1_row_is_checked():
    # Table I has 17 rows; the csv adds the three HPF constants and the SCR
    assert sum(r["source"] == "Table I" for r in ROWS) == 17 and len(ROWS) == 21
