"""dfiglab.core.roots.near_axis_zeros against zeros placed by construction."""

from __future__ import annotations

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from dfiglab.core.roots import near_axis_zeros
from dfiglab.core.winding import refine_path


def _rational(zeros, poles):
    zeros, poles = np.asarray(zeros), np.asarray(poles)

    def fun(s):
        s = np.asarray(s, complex)[:, None]
        return np.prod(s - zeros[None, :], axis=1) / np.prod(s - poles[None, :], axis=1)
    return fun


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.floats(0.005, 3.0), st.booleans(), st.floats(-2000.0, 2000.0)),
                min_size=1, max_size=4),
       st.floats(-2000.0, 2000.0))
def test_placed_zeros_are_found(near, far_im):
    """Zeros sigma + j w (|sigma| 0.005-3 1/s, either side) of a rational function with
    a far zero (Re -80) and poles at Re -50 are all returned to 1e-8 relative, and the far
    zero and the poles are not, from a 1 Hz axis refined to 0.3 rad steps."""
    zeros = [complex(-s if left else s, w) for s, left, w in near]
    # keep the placed zeros apart (a pair within a few widths is one feature on the axis)
    for i, a in enumerate(zeros):
        for b in zeros[:i]:
            assume(abs(a.imag - b.imag) >= 10 * (abs(a.real) + abs(b.real)) + 1.0)
    far = complex(-80.0, far_im)
    poles = [complex(-50.0, w) for w in (-1500.0, 0.0, 900.0, 1700.0)]
    fun = _rational([*zeros, far], poles)
    f = np.linspace(-400.0, 400.0, 801)                   # [Hz], |w| <= 2513 rad/s

    def on_axis(x):
        return fun(2j * np.pi * x)

    f, v, _ = refine_path(f, on_axis(f), on_axis, tol_rad=0.3, max_passes=14)
    got = near_axis_zeros(fun, f, v, max_re_per_s=10.0)
    assert len(got) == len(zeros)
    for z in zeros:
        assert min(abs(g - z) for g in got) < 1e-8 * (1 + abs(z))


def test_nothing_near_the_axis():
    """Zeros 20 1/s or more from the axis and a pole 5 1/s from it (its turn is a zero's
    seen from the other side): nothing within 10 1/s is returned."""
    fun = _rational([complex(-20.0, 300.0), complex(25.0, -40.0)], [complex(-5.0, 0.0)])
    f = np.linspace(-200.0, 200.0, 401)
    v = fun(2j * np.pi * f)
    assert near_axis_zeros(fun, f, v, max_re_per_s=10.0) == ()
