"""Network state space at speed (issue 20): the least-damped modes by block shift-and-invert
Krylov checked against the dense QZ (every eigenvalue of the covered strip, with its
multiplicity, to 1e-8 relative), on farms and seeded random networks from stable to
strongly unstable."""

import tomllib

import numpy as np
import pytest

from dfiglab.errors import AnalysisError
from dfiglab.network.netfile import apply_sets, network_from_dict, parse_set
from dfiglab.network.nodal import build_network_system
from dfiglab.network.sparse_modes import least_damped_modes
from dfiglab.network.stability import network_gnc
from dfiglab.network.statespace import network_model, network_modes
from dfiglab.network.templates import farm_template
from tests.network.test_network_stability import random_network

PADE = parse_set("turbine.*.converter.delay_model=pade")


def _farm(strings, per, k=0.0):
    data = tomllib.loads(farm_template(strings, per, k))
    return network_from_dict(apply_sets(data, [PADE]))


def _in_strip(lam, covered):
    lo, hi, f_max = covered
    return lam[(lam.real >= lo) & (lam.real <= hi) & (lam.imag >= -1e-9 * np.abs(lam))
               & (lam.imag <= 2 * np.pi * f_max)]


def _clusters(lam, tol):
    """Groups of eigenvalues within tol (relative) of each other: (mean, count)."""
    out = []
    for z in sorted(lam, key=lambda v: (v.real, v.imag)):
        for c in out:
            if abs(c[0] / c[1] - z) <= tol * abs(z):
                c[0] += z
                c[1] += 1
                break
        else:
            out.append([z, 1])
    return [(s / n, n) for s, n in out]


def _check_against_dense(model, **kw):
    ld = least_damped_modes(model, method="sparse", **kw)
    dense = network_modes(model)
    ref = _in_strip(dense.eigenvalues, ld.covered)
    # a multiple eigenvalue (alike turbines in symmetric positions) is split by QZ by about
    # sqrt(eps) |z| (it is semisimple): compare the clusters' means (well conditioned) and
    # counts; a simple eigenvalue is its own cluster
    got, want = _clusters(ld.strip, 1e-6), _clusters(ref, 1e-6)
    assert sum(n for _, n in got) == ref.size, (len(got), len(want))
    assert len(got) == len(want)
    for z, n in want:
        k = int(np.argmin([abs(g - z) for g, _ in got]))
        assert abs(got[k][0] - z) <= 1e-8 * abs(z), (z, got[k])
        assert got[k][1] == n, (z, n, got[k][1])
    return ld, dense


def test_farm_strip_is_the_dense_spectrum_with_multiplicities():
    # 3 identical strings of 3: the intra-farm modes are double eigenvalues
    ld, dense = _check_against_dense(network_model(build_network_system(_farm(3, 3, 0.4))))
    assert ld.block >= 4
    counts = [n for _, n in _clusters(ld.strip, 1e-6)]
    assert max(counts) >= 2                              # the double ones are there twice
    assert ld.strip.size >= 10
    # simple modes: the same participation factors as the dense decomposition
    n_simple = 0
    for j, z in enumerate(ld.modes.eigenvalues):
        d = np.abs(dense.eigenvalues - z)
        k = int(np.argmin(d))
        if np.partition(d, 1)[1] > 1e-3 * abs(z):
            n_simple += 1
            np.testing.assert_allclose(np.abs(ld.modes.participation[j]),
                                       np.abs(dense.participation[k]), rtol=1e-5, atol=1e-7)
            np.testing.assert_allclose(ld.modes.participation[j].sum(), 1.0, atol=1e-9)
    assert n_simple >= 1


@pytest.mark.parametrize("seed", [3, 9, 11, 20])
def test_random_networks_strip_and_rhp_count(seed):
    from dfiglab.network.loadflow import NoLoadFlowError
    try:
        nsys = build_network_system(random_network(seed))
    except NoLoadFlowError:
        pytest.skip("no load flow for this seed")
    model = network_model(nsys)
    ld, dense = _check_against_dense(model)
    lam = dense.eigenvalues
    rhp = lam[lam.real > 1e-6 * np.maximum(1.0, np.abs(lam))]
    if np.all(np.abs(rhp.imag) <= 2 * np.pi * ld.covered[2]) and np.all(rhp.real < 100.0):
        # every RHP mode in the strip: the count is the GNC's (exact, frequency domain)
        assert ld.rhp_count == rhp.size == network_gnc(nsys).closed_loop_rhp_poles


def test_least_damped_are_the_rightmost_and_the_strip_widens():
    model = network_model(build_network_system(_farm(2, 2, 0.3)))
    dense = network_modes(model).eigenvalues
    upper = np.sort_complex(dense[dense.imag >= -1e-9 * np.abs(dense)])
    right = upper[np.argsort(-upper.real, kind="stable")]
    n = 30                                               # more than the default strip holds
    ld = least_damped_modes(model, n_modes=n, f_max_hz=40000.0, method="sparse")
    assert ld.covered[0] < -40.0                        # widened
    # (double eigenvalues of the two alike strings are split by QZ by ~sqrt(eps): 1e-6)
    np.testing.assert_allclose(np.sort(ld.modes.eigenvalues.real), np.sort(right[:n].real),
                               rtol=1e-6)


@pytest.mark.parametrize("kw, named", [({"re_min": 5.0, "re_max": 1.0}, "re_min"),
                                       ({"f_max_hz": -1.0}, "f_max_hz"),
                                       ({"re_min": float("nan")}, "re_min")])
def test_bad_strip_is_refused_by_name(kw, named):
    model = network_model(build_network_system(_farm(1, 1)))
    with pytest.raises(AnalysisError, match=named):
        least_damped_modes(model, method="sparse", **kw)
