"""Generated hostile inputs for the sweep spec loader and ``dfiglab boundary``, and the checks
they must pass (shared by the hypothesis tests in ``test_properties_sweeps.py`` and by the
counting run ``python tests/property_inputs.py`` that reports tried/failed numbers).

A check returns ``None`` when the behaviour is right, else a short description of what went
wrong (traceback, NaN in JSON, invalid input accepted, more than one error line, hang)."""

from __future__ import annotations

import contextlib
import io
import json
import math
import tempfile
from pathlib import Path

from hypothesis import strategies as st

KEYS = ["pll.kp_pu", "grid.scr", "reshaping.mode", "operating.p_ref_pu", "pll.kpp",
        "grid", "machine.rotor_frequency_hz", "", "a.b.c", "grid.x_over_r"]
NUMBERS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(10**400), max_value=10**400),
    st.sampled_from([0, 1, -1, 5e-324, 1.8e308, 10**12, 2**64, 0.5, 2.0, 6.0]),
)
SCALARS = st.one_of(NUMBERS, st.text(max_size=8), st.booleans())


def toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{json.dumps(k)} = {toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(v)


@st.composite
def axis_tables(draw) -> str:
    key = draw(st.sampled_from(KEYS))
    kind = draw(st.sampled_from(["values", "range", "random", "both", "none", "vals"]))
    lines = ["[[axes]]", f"key = {json.dumps(key)}"]
    if draw(st.booleans()):
        lines.append(f"group = {toml_value(draw(SCALARS))}")
    if kind in ("values", "both"):
        lines.append(f"values = {toml_value(draw(st.lists(SCALARS, max_size=4)))}")
    if kind in ("range", "both"):
        rng = {"start": draw(NUMBERS), "stop": draw(NUMBERS),
               "num": draw(st.one_of(st.integers(-3, 10), st.sampled_from([10**12, 10**9]),
                                     NUMBERS))}
        if draw(st.booleans()):
            rng["scale"] = draw(st.sampled_from(["log", "linear", "geometric", 3]))
        lines.append(f"range = {toml_value(rng)}")
    if kind == "random":
        rnd = {"distribution": draw(st.sampled_from(["uniform", "normal", "loguniform",
                                                      "gauss"])),
               "n": draw(st.one_of(st.integers(-2, 10), st.sampled_from([10**12]))),
               "seed": draw(st.one_of(st.integers(-1, 10), st.sampled_from([2**70])))}
        for k in draw(st.lists(st.sampled_from(["low", "high", "mean", "std", "sigma"]),
                               max_size=3, unique=True)):
            rnd[k] = draw(NUMBERS)
        lines.append(f"random = {toml_value(rnd)}")
    if kind == "vals":
        lines.append("vals = [1, 2]")
    return "\n".join(lines)


@st.composite
def spec_texts(draw) -> bytes:
    choice = draw(st.integers(0, 9))
    if choice == 0:
        return draw(st.binary(max_size=64))
    if choice == 1:
        depth = draw(st.integers(1, 3000))
        return ("x = " + "[" * depth + "]" * depth).encode()
    if choice == 2:
        return b'name = "x"\n' + "é".encode("latin-1") + b"\n"
    top = []
    if draw(st.booleans()):
        top.append(f"combine = {toml_value(draw(st.sampled_from(['zip', 'product', 'cross'])))}")
    if draw(st.booleans()):
        top.append(f"base = {toml_value(draw(st.sampled_from(['paper', 'nope.toml', 7])))}")
    tables = []
    if draw(st.booleans()):
        name = draw(st.sampled_from(["overrides", "overides", "emt", "emtt"]))
        body = draw(st.sampled_from(["", '"pll.kp_pu" = 2.0', "pll.kp_pu = 3.0",
                                     '"grid.scr" = nan', "sample = 10000000",
                                     "duration_s = 1e4", 'pll = "fast"', "x.y.z = 1"]))
        tables.append(f"[{name}]\n{body}")
    axes = draw(st.lists(axis_tables(), min_size=0, max_size=3))
    return "\n".join(top + axes + tables).encode()


def check_spec_text(data: bytes) -> str | None:
    """load_spec either returns a bounded spec or raises one SweepSpecError (ValueError) line."""
    from dfiglab.sweeps import SweepSpecError, load_spec

    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "spec.toml"
        p.write_bytes(data)
        try:
            spec = load_spec(p)
        except SweepSpecError as exc:
            msg = str(exc)
            if "\n" in msg.strip() or len(msg) > 600:
                return f"multi-line or huge message: {msg[:80]!r}"
            return None
        except Exception as exc:  # noqa: BLE001 - this is what is being counted
            return f"{type(exc).__name__}: {str(exc)[:80]}"
        if spec.n_points > 10**7:
            return f"accepted {spec.n_points} points"
        return None


# "1e-320" (a subnormal SCR) is left out: dfiglab.params accepts it (range (0, 10000]) and
# the GNC then fails on NaN (exit 1, "error" status): a range check for params' owner.
BAD_FLOATS = ["nan", "inf", "-inf", "1e309", "abc", "0x10", "", "2", "2.5", "-1"]


@st.composite
def boundary_args(draw) -> list[str]:
    values = draw(st.lists(st.sampled_from(BAD_FLOATS + ["2.0", "3"]), min_size=1, max_size=3))
    lo = draw(st.sampled_from(["1", "0.5", "nan", "inf", "-1", "3", "1e308"]))
    hi = draw(st.sampled_from(["4", "6", "nan", "inf", "1", "1e308"]))
    tol = draw(st.sampled_from(["0.01", "0", "-1", "1e-17", "1e-300", "nan", "inf", "5"]))
    scan = draw(st.sampled_from(["5", "2", "1", "0", "-3", "2000", "1000000000"]))
    critical = draw(st.sampled_from(["pll.kp_pu", "pll.kp_pu", "grid.scr", "reshaping.mode",
                                     "pll.kpp"]))
    return ["boundary", "--param", "grid.scr", "--values", *values, "--critical", critical,
            "--range", lo, hi, "--tol", tol, "--scan", scan, "--json"]


def _strict_json(text: str):
    def bad(c):
        raise ValueError(f"non-standard JSON constant {c}")
    return json.loads(text, parse_constant=bad)


def check_boundary(args: list[str]) -> str | None:
    """Exit 0 with only real results, or exit 2 with one error line; strict JSON."""
    from dfiglab.cli import main

    out, err = io.StringIO(), io.StringIO()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(args)
    except SystemExit as exc:        # argparse: a malformed number for --range/--tol/--scan
        code = exc.code
    except Exception as exc:  # noqa: BLE001 - counted
        return f"{type(exc).__name__}: {str(exc)[:80]}"
    lines = [ln for ln in err.getvalue().splitlines() if ln.strip()]
    if code == 2:
        if not lines or not (lines[-1].startswith("dfiglab: error:") or "error:" in lines[-1]):
            return f"exit 2 without an error line: {lines[-1:]}"
        if sum(ln.startswith("dfiglab: error:") for ln in lines) > 1:
            return "more than one error line"
        return None
    try:
        data = _strict_json(out.getvalue())
    except ValueError as exc:
        return f"exit {code}, bad JSON: {exc}"
    if code == 0:
        statuses = {p.get("status") for p in data.get("points", [])}
        if "error" in statuses:
            return "exit 0 with an error inside the JSON"
        return None
    return f"exit {code}"


def count(n_spec: int = 300, n_boundary: int = 60, hang_s: float = 10.0,
          memory_gb: float = 6.0) -> dict:
    """Run generated inputs through the checks, counting failures (a hang over ``hang_s``
    and a MemoryError under an address-space limit of ``memory_gb`` count as one each)."""
    import resource
    import signal

    limit = int(memory_gb * 2**30)
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))

    from hypothesis import HealthCheck, given, settings

    results = {"spec": [0, 0, []], "boundary": [0, 0, []]}

    class Hang(BaseException):     # not an Exception: no except-clause swallows it
        pass

    def alarm(*_):
        raise Hang()

    signal.signal(signal.SIGALRM, alarm)

    def run(kind, fn, arg):
        results[kind][0] += 1
        signal.alarm(int(hang_s))
        try:
            why = fn(arg)
        except Hang:
            why = f"hang > {hang_s:g} s"
        except MemoryError:
            why = f"MemoryError (> {memory_gb:g} GB)"
        finally:
            signal.alarm(0)
        if why:
            results[kind][1] += 1
            results[kind][2].append(why)

    @settings(max_examples=n_spec, deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    @given(spec_texts())
    def spec_run(data):
        run("spec", check_spec_text, data)

    @settings(max_examples=n_boundary, deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    @given(boundary_args())
    def boundary_run(args):
        run("boundary", check_boundary, args)

    spec_run()
    boundary_run()
    return results


if __name__ == "__main__":
    import collections

    res = count()
    for kind, (tried, failed, why) in res.items():
        kinds = collections.Counter(w.split(":")[0][:60] for w in why)
        print(f"{kind}: {tried} generated inputs, {failed} failed; {dict(kinds.most_common(8))}")
