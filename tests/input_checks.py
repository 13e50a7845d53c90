"""Checks and input strategies of the property-based input suite
(tests/test_input_properties.py), kept apart so that a script can replay the same inputs
against another version of dfiglab and count failures (see the module's ``__main__``).

Each ``check_*`` returns ``None`` when the contract holds, else a short failure kind:
``traceback`` (an exception other than the documented ones escaped), ``json`` (output not
strict JSON: NaN/Infinity or unparsable), ``lines`` (error not on one line), ``exit``
(exit status not 0 or 2), ``accepted`` (an invalid value was accepted), ``nan`` (a valid
input gave NaN, written as null, where a number must exist).
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import traceback

from hypothesis import strategies as st

# --- strategies --------------------------------------------------------------------------
NASTY_TEXT = ["0x10", "1_000", "nan", "NaN", "inf", "-inf", "+inf", "infinity", "5e-324",
              "1.8e308", "1e400", "-1e400", "-0", "true", "false", "True", "yes", "", " ",
              "'gz1'", '"gz1"', "gz1", "none", "sampled", "1" * 5000, "9" * 400, "1e-320",
              "+2.57", ".5", "5.", "2.57", "0", "-1", "1e3", "1E3", "0b11", "0o7", "1,5",
              "[1]", "{a=1}", "2.57 # x", "\x00", "\u00e9", "2", "2.0", "1e-12", "1e-4",
              "0.01", "100", "1000", "1001", "1e4", "3", "1e99"]


def keys_strategy():
    from dfiglab.params import PAPER_CASE, case_to_dict
    keys = [f"{s}.{k}" for s, v in case_to_dict(PAPER_CASE).items() if s != "name" for k in v]
    bogus = ["grid.scrr", "gird.scr", "grid.", ".scr", "grid.scr.x", "name", "", "grid",
             "pll.kp_pu ", "PLL.kp_pu"]
    return st.sampled_from(keys + bogus)


def raw_value_strategy():
    """Values as typed on a command line."""
    return st.one_of(
        st.sampled_from(NASTY_TEXT),
        st.floats(allow_nan=True, allow_infinity=True).map(repr),
        st.floats(min_value=-10, max_value=10).map(lambda x: f"{x:.4g}"),
        st.integers(min_value=-10**30, max_value=10**30).map(str),
        st.text(max_size=12),
    )


def typed_value_strategy():
    """Values as a TOML file or a Python caller gives them."""
    return st.one_of(
        st.floats(allow_nan=True, allow_infinity=True),
        st.floats(min_value=-1e4, max_value=1e4),
        st.integers(min_value=-2**70, max_value=2**70),
        st.sampled_from([10**400, -(10**400), 5e-324, 1.8e308, 0, 1, 2, 0.0, -0.0]),
        st.booleans(), st.text(max_size=10), st.sampled_from(NASTY_TEXT), st.none(),
        st.lists(st.integers(), max_size=2),
        st.dictionaries(st.text(max_size=3), st.integers(), max_size=2),
    )


def in_range_override_strategy():
    """(key, text) with the value inside the key's documented range, to exercise the
    numerics rather than the validation."""
    from dfiglab.params import PARAMETERS

    def values(spec):
        if spec.allowed:
            return st.sampled_from(spec.allowed)
        if spec.unit == "bool":
            return st.sampled_from(["true", "false"])
        lo = spec.low if spec.low is not None else -1e3
        hi = spec.high if spec.high is not None else 1e3
        if spec.unit == "1 (integer)":
            return st.integers(int(lo), int(hi)).map(str)
        if lo > 0 and hi / lo > 100:        # log-uniform over wide positive ranges
            return st.floats(math.log10(lo), math.log10(hi)).map(lambda e: f"{10**e:.6g}")
        return st.floats(lo, hi).map(lambda x: f"{x:.6g}")

    return st.sampled_from(sorted(PARAMETERS)).flatmap(
        lambda k: st.tuples(st.just(k), values(PARAMETERS[k])))


def toml_value_text():
    return st.one_of(
        st.sampled_from(["nan", "inf", "-inf", "0x10", "1_000", "1e400", "5e-324", "true",
                         "\"gz1\"", "\"inf\"", "[1, 2]", "{a = 1}", "1979-05-27", "2.0",
                         "3", "-1", "0", "\"\"", "1" * 5000, "0x" + "f" * 400]),
        st.floats(allow_nan=False, allow_infinity=False).map(repr),
        st.integers(-10**25, 10**25).map(str),
        st.text(max_size=8).map(json.dumps),
    )


def toml_document_strategy():
    """Case TOML documents: known and misspelt sections and keys, odd values, deep nesting,
    stray bytes; returned as bytes."""
    from dfiglab.params import PAPER_CASE, case_to_dict
    d = case_to_dict(PAPER_CASE)
    sections = [s for s in d if s != "name"] + ["gird", "machine.sub", "Grid", "x"]
    fields = sorted({k for s in d if s != "name" for k in d[s]}) + ["foo", "scrr", ""]
    table = st.tuples(st.sampled_from(sections),
                      st.lists(st.tuples(st.sampled_from(fields), toml_value_text()),
                               max_size=4))
    doc = st.lists(table, max_size=4).map(
        lambda ts: "\n".join(f"[{s}]\n" + "".join(f"{k} = {v}\n" for k, v in kv)
                             for s, kv in ts))
    deep = st.integers(1, 3000).map(lambda n: "a = " + "[" * n + "]" * n + "\n")
    deep_tables = st.integers(1, 300).map(
        lambda n: "[" + ".".join(["t"] * n) + "]\nx = 1\n")
    top = st.sampled_from(['name = "x"\n', "name = 5\n", "scr = 2\n", 'base = "generic_2mw"\n',
                           'base = "nope"\n', ""])
    text = st.one_of(st.tuples(top, doc).map("".join), deep, deep_tables)
    raw = text.map(lambda t: t.encode("utf-8"))
    junk = st.tuples(raw, st.binary(min_size=1, max_size=4), st.integers(0, 50)).map(
        lambda t: t[0][:t[2]] + t[1] + t[0][t[2]:])
    return st.one_of(raw, raw, junk)


# --- checks ------------------------------------------------------------------------------
def _strict(text: str) -> None:
    def refuse(name):
        raise ValueError(f"non-strict JSON constant {name}")
    json.loads(text, parse_constant=refuse)


def run_cli(argv: list[str]) -> tuple[int | str, str, str]:
    """main(argv) in-process; returns (status or 'traceback', stdout, stderr)."""
    from dfiglab.cli import main
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else 2
        except Exception:  # noqa: BLE001 - exactly what the property forbids
            return "traceback", out.getvalue(), err.getvalue() + traceback.format_exc()
    return code, out.getvalue(), err.getvalue()


def _has_null(x) -> bool:
    if x is None:
        return True
    if isinstance(x, dict):
        return any(_has_null(v) for v in x.values())
    if isinstance(x, list):
        return any(_has_null(v) for v in x)
    return False


def check_cli(argv: list[str], numbers_exist: bool = False) -> str | None:
    """``numbers_exist``: an ``analyze --json`` that exits 0 has no null (no NaN) in its
    GNC result, intersections, poles and operating point."""
    code, out, err = run_cli(argv)
    if code == "traceback" or "Traceback" in err:
        return "traceback"
    if code not in (0, 2):
        return "exit"
    if code == 2 and len([ln for ln in err.splitlines() if ln.strip()]) != 1:
        return "lines"
    if "--json" in argv and out.strip():
        try:
            _strict(out)
        except ValueError:
            return "json"
        if numbers_exist and code == 0:
            d = json.loads(out)
            if _has_null([d.get(k) for k in ("gnc", "intersections", "closed_loop_poles",
                                              "operating_point")]):
                return "nan"
    return None


def check_override(key, value) -> str | None:
    """with_overrides either refuses (ParameterError) or gives a case whose value is the
    finite number (or allowed string/bool) it was given."""
    from dfiglab.params import PAPER_CASE, ParameterError, with_overrides
    try:
        case = with_overrides(PAPER_CASE, {key: value})
    except ParameterError:
        return None
    except Exception:  # noqa: BLE001
        return "traceback"
    if key == "name":
        return None
    section, _, name = key.partition(".")
    got = getattr(getattr(case, section), name)
    if isinstance(got, float):
        if math.isnan(got) or (math.isinf(got) and key != "grid.x_over_r"):
            return "accepted"
        if isinstance(value, str) and any(t in value.lower() for t in ("0x", "_", "0b", "0o")):
            return "accepted"
        if 0 < abs(got) < 1e-30:
            return "accepted"                    # sub-1e-30 magnitudes are never physical
    return None


def check_toml(data: bytes, tmp_dir) -> str | None:
    from dfiglab.params import ParameterError, load_case
    path = tmp_dir / "case.toml"
    path.write_bytes(data)
    try:
        case = load_case(path)
    except ParameterError:
        return None
    except Exception:  # noqa: BLE001
        return "traceback"
    if "[gird]" in data.decode("utf-8", "replace"):
        return "accepted"                        # a misspelt (empty) table is not a no-op
    for section in ("machine", "converter", "current_control", "pll", "reshaping", "grid",
                    "operating"):
        for k, v in vars(getattr(case, section)).items():
            if isinstance(v, float) and (math.isnan(v) or (math.isinf(v) and k != "x_over_r")):
                return "accepted"
    return None
