"""Source-level inlining of a shared step into a kernel (``dfiglab.emt.splice.splice_calls``):
the same results as the call on plain functions (mutated arrays, rebound parameters,
arguments that are expressions, tuple returns), refusals of the shapes it cannot paste,
and the single-turbine kernel built with it equal bit for bit to the one built with
numba's IR inlining (``inline_copy``, the way it was built before)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dfiglab.emt import SimEvent, SimOptions, simulate_case
from dfiglab.emt import kernels as K
from dfiglab.emt.jit import inline_copy
from dfiglab.emt.splice import SpliceError, splice_calls
from dfiglab.params import PAPER_CASE, with_overrides

SCALE = 3.0


def step(buf, x, k, n):
    """Mutates ``buf``, rebinds ``x``, reads a global and a builtin; returns a tuple."""
    total = 0.0
    for i in range(n):
        buf[i] += x * SCALE
        total += buf[i]
    x = x + 1.0
    return total, abs(x) + math.sqrt(k)


def side(buf, v):
    buf[0] = v


def caller(buf, x, m):
    a = 0.0
    out = []
    for j in range(3):
        a, b = step(buf, x + j, m[j], 2)
        side(buf, a)
        out.append((a, b, x))
    return out, buf.copy()


def test_spliced_caller_equals_the_caller_with_calls():
    spliced = splice_calls(caller, {"step": step, "side": side}, dict(globals()))
    assert "step" not in spliced.__code__.co_names            # no call left
    assert "side" not in spliced.__code__.co_names
    assert "step__total" in spliced.__code__.co_varnames      # its locals, renamed
    m = np.array([4.0, 9.0, 16.0])
    want = caller(np.arange(3.0), 0.5, m)
    got = spliced(np.arange(3.0), 0.5, m)
    assert got[0] == want[0]
    np.testing.assert_array_equal(got[1], want[1])


def test_splice_does_not_touch_the_template_or_the_namespace_it_does_not_need():
    ns = dict(globals())
    before = caller.__code__
    splice_calls(caller, {"step": step}, ns)
    assert caller.__code__ is before
    assert ns["caller"] is caller


def early(x):
    if x > 0:
        return 1.0
    return 2.0


def keyword(x, y=1.0):
    return x + y


def nested(x):
    f = lambda t: t + 1  # noqa: E731
    return f(x)


def uses_early(x):
    a = early(x)
    return a


def uses_keyword(x):
    a = keyword(x)
    return a


def uses_nested(x):
    a = nested(x)
    return a


def uses_step_by_keyword(buf):
    a, b = step(buf, 1.0, 4.0, n=2)
    return a, b


# --- the shapes of the network kernel: early returns, recursion, hoisting, returned calls --
def classify(x, y):
    """A chain of early returns (as the PLL slot dispatch and the divergence checks)."""
    if x > 1.0:
        return 3, y
    elif x < -1.0:
        if y > 0.0:
            return 2, -y
        return 1, y * y
    z = x + y
    return 0, z


def first_over(buf, limit):
    """A return inside a loop: pasteable only where the caller returns the result."""
    for i in range(buf.shape[0]):
        if buf[i] > limit:
            return i
    return -1


def hold(buf, n, v):
    """A bare return ending a branch (as hold_through_delay)."""
    if n == 0:
        buf[0] = v
        return
    buf[n] = v
    buf[0] += 1.0


def pair(buf, x):
    """Calls two other callees (pasted in turn) and mutates ``buf``."""
    k, z = classify(x, buf[0])
    hold(buf, k, z)
    return z, float(k)


def uses_shapes(buf, xs, out):
    for x in xs:
        k, (a, b) = classify(x, 0.5), pair(buf, x)        # two calls in one tuple value
        c = 2.0 * pair(buf, x)[1] + 1.0                    # indexed, in an expression
        if classify(-x, x)[0] > 1:                         # in an if test
            c += 1.0
        out.append((k, a, b, c, buf.copy()))
    return last_over(buf, 2.5)


def last_over(buf, limit):
    return first_over(buf, limit)                          # the callee's returns kept


SHAPES = {"classify": classify, "first_over": first_over, "hold": hold, "pair": pair,
          "last_over": last_over}


def test_spliced_shapes_equal_the_calls():
    spliced = splice_calls(uses_shapes, SHAPES, dict(globals()))
    for name in SHAPES:
        assert name not in spliced.__code__.co_names, name  # every call pasted
    assert "hold__n" not in spliced.__code__.co_varnames   # a plain-name argument is used
    xs = np.array([2.0, -2.0, 0.25, -0.5, 1.5, -3.0, 0.0])
    want, got = [], []
    assert spliced(np.arange(4.0), xs, got) == uses_shapes(np.arange(4.0), xs, want)
    for g, w in zip(got, want, strict=True):
        assert g[:4] == w[:4]
        np.testing.assert_array_equal(g[4], w[4])


def test_spliced_early_returns_equal_the_call_on_random_inputs():
    rng = np.random.default_rng(7)
    spliced = splice_calls(uses_early, {"early": early}, dict(globals()))
    for x in rng.normal(0.0, 2.0, 50):
        assert spliced(x) == uses_early(x)


_SPLICED_SHAPES = splice_calls(uses_shapes, SHAPES, dict(globals()))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-4.0, 4.0), min_size=0, max_size=8),
       st.lists(st.floats(-3.0, 3.0), min_size=4, max_size=4))
def test_spliced_shapes_equal_the_calls_on_any_input(xs, buf):
    """Every branch of the early returns, the loop return and the mutations of ``buf``:
    the same results as the calls, for any inputs."""
    want, got = [], []
    b1, b2 = np.array(buf), np.array(buf)
    assert _SPLICED_SHAPES(b1, np.array(xs), got) == uses_shapes(b2, np.array(xs), want)
    np.testing.assert_array_equal(b1, b2)
    for g, w in zip(got, want, strict=True):
        assert g[:4] == w[:4]
        np.testing.assert_array_equal(g[4], w[4])


def assigned_first_over(buf):
    i = first_over(buf, 1.0)
    return i


def conditional(buf, x):
    a = early(x) if x > 0 else 0.0
    return a


def after_subscript(buf, x):
    a = buf[0] + early(x)
    return a


def falls_through(x):
    if x > 0:
        if x > 1:
            return 1.0
    return 2.0


def uses_falls_through(x):
    a = falls_through(x)
    return a


def as_value(x):
    f = early
    return f(x)


def recursive(x):
    a = recursive(x)
    return a


def reads_x():
    return x_global + 1.0


x_global = 2.0


def shadows(x_global):
    a = reads_x()
    return a + x_global


@pytest.mark.parametrize("template, name, callee, message", [
    (uses_keyword, "keyword", keyword, "plain positional"),
    (uses_nested, "nested", nested, "Lambda"),
    (uses_step_by_keyword, "step", step, "by position"),
    (uses_early, "step", step, "not called"),
    (assigned_first_over, "first_over", first_over, "Return inside a For"),
    (conditional, "early", early, "conditional"),
    (after_subscript, "early", early, "follows a subscript"),
    (uses_falls_through, "falls_through", falls_through, "can also fall through"),
    (as_value, "early", early, "other than called"),
    (recursive, "recursive", recursive, "calls itself"),
    (shadows, "reads_x", reads_x, "a local of shadows"),
])
def test_splice_refuses_what_it_cannot_paste(template, name, callee, message):
    with pytest.raises(SpliceError, match=message):
        splice_calls(template, {name: callee}, dict(globals()))


def test_splice_refuses_a_global_bound_to_another_object():
    ns = dict(globals(), SCALE=4.0)
    with pytest.raises(SpliceError, match="SCALE"):
        splice_calls(caller, {"step": step}, ns)
    splice_calls(caller, {"step": step}, ns, rebound=("SCALE",))     # unless allowed


def _ir_inlined(template, callees, namespace):
    """The way the kernel was built before: numba's IR inlining of the same callees."""
    for name, fn in callees.items():
        namespace[name] = inline_copy(fn)
    return template


@pytest.mark.parametrize("pll, sets", [
    ("sampled", {"pll.kp_pu": 2.57, "reshaping.mode": "gz1"}),
    ("continuous", {"outer.enabled": True, "drive_train.enabled": True,
                    "current_control.decoupling": "feed_forward", "grid.x_over_r": 10.0,
                    "model.include_stator_resistance": True}),
])
def test_spliced_kernel_is_the_ir_inlined_kernel_bit_for_bit(monkeypatch, pll, sets):
    """A 1 deg phase step: every record column of the spliced kernel equals the IR-inlined
    kernel's exactly (the same floating-point operations in the same order)."""
    case = with_overrides(PAPER_CASE, sets)

    def run():
        r = simulate_case(case, 0.05, events=[SimEvent(0.01, grid_phase_step_deg=1.0)],
                          options=SimOptions(pll=pll), raise_on_divergence=False)
        return r.timeseries.values

    spliced = run()
    monkeypatch.setattr(K, "_KERNELS", {})
    monkeypatch.setattr(K, "splice_calls", _ir_inlined)
    inlined = run()
    np.testing.assert_array_equal(spliced, inlined)
    assert np.ptp(spliced[:, 1:], axis=0).max() > 1e-3          # the step moved the run
