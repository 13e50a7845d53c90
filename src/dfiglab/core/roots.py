"""Vectorised root refinement: in many real brackets at once (no Python loop over brackets),
and of the zeros of an analytic function that lie near the imaginary axis."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["bracketed_roots", "near_axis_zeros", "polished_zeros"]


def bracketed_roots(fun, a: np.ndarray, b: np.ndarray, ga: np.ndarray, gb: np.ndarray,
                    xtol: float = 1e-12, max_iter: int = 40) -> np.ndarray:
    """Roots of a real function ``fun`` in every bracket [a, b] at once: safeguarded Newton.

    Parameters
    ----------
    fun : vectorised real function, (m,) -> (m,); called with the brackets' trial points
        (and the same points + h for the derivative) concatenated, so it may tell brackets
        apart by position modulo the number of brackets.
    a, b : (n,) bracket ends with ``ga = fun(a)``, ``gb = fun(b)`` of opposite signs.
    xtol : relative tolerance on the root.
    max_iter : bound on the iterations.

    Returns
    -------
    (n,) roots. Each iteration evaluates ``fun`` once on all brackets at x and x + h (the
    derivative by a forward difference), keeps the half that holds the sign change, and
    falls back to bisection when the Newton step would leave it; converges in 3-4
    iterations from a regula-falsi start.
    """
    a, b, ga, gb = (np.array(v, dtype=float) for v in (a, b, ga, gb))
    with np.errstate(divide="ignore", invalid="ignore"):
        x = (a * gb - b * ga) / (gb - ga)
    x = np.where(np.isfinite(x) & (x > np.minimum(a, b)) & (x < np.maximum(a, b)), x,
                 0.5 * (a + b))
    n = x.size
    for _ in range(max_iter):
        h = 1e-7 * np.maximum(1.0, np.abs(x))
        g2 = fun(np.concatenate([x, x + h]))
        gx, dg = g2[:n], (g2[n:] - g2[:n]) / h
        left = np.sign(gx) == np.sign(ga)
        a, ga = np.where(left, x, a), np.where(left, gx, ga)
        b, gb = np.where(left, b, x), np.where(left, gb, gx)
        with np.errstate(divide="ignore", invalid="ignore"):
            newton = x - gx / dg
        lo, hi = np.minimum(a, b), np.maximum(a, b)
        inside = np.isfinite(newton) & (newton > lo) & (newton < hi)
        x_new = np.where(inside, newton, 0.5 * (a + b))
        # Newton converges quadratically: once a Newton step is below sqrt(xtol), the
        # next correction would be below xtol, so the updated x is accepted as is
        done = inside & (np.abs(x_new - x) < math.sqrt(xtol) * np.maximum(1.0, np.abs(x)))
        x = x_new
        if np.all(done | (gx == 0) | (np.abs(b - a) < xtol * np.maximum(1.0, np.abs(x)))):
            break
    return x


def near_axis_zeros(fun, f_hz: np.ndarray, values: np.ndarray, max_re_per_s: float,
                    max_seeds: int = 64, max_iter: int = 40) -> tuple[complex, ...]:
    """Zeros z of an analytic ``fun`` with |Re z| <= ``max_re_per_s``, from its samples on
    the imaginary axis.

    A simple zero z = sigma + j w_0 turns arg fun(j w) at the rate -sigma / (sigma^2 +
    (w - w_0)^2) [rad/(rad/s)], 2 pi / |sigma| [rad/Hz] at its peak w = w_0. Every step of
    the samples whose rate is a local peak above half that of a zero at ``max_re_per_s``
    seeds Newton's method at j w_step - sign(rate) 2 pi / |rate| (the zero's side and
    distance the rate implies); the iterates that converge to a zero within the bound are
    returned. The samples must resolve the turns (steps of a few tenths of a radian,
    :func:`dfiglab.core.winding.refine_path`); a zero whose turn a step aliases is missed.

    Parameters
    ----------
    fun : vectorised analytic function of complex s [rad/s], (m,) -> (m,) complex.
    f_hz : (n,) increasing axis frequencies [Hz] (s = j 2 pi f).
    values : (n,) ``fun`` at those frequencies.
    max_re_per_s : bound on |Re z| [1/s].
    max_seeds : bound on the Newton starts (the fastest-turning steps are kept).
    max_iter : bound on the Newton iterations.

    Returns
    -------
    tuple of complex zeros [1/s], sorted by imaginary part, duplicates merged.
    """
    f = np.asarray(f_hz, dtype=float)
    v = np.asarray(values, dtype=complex)
    with np.errstate(divide="ignore", invalid="ignore"):
        rate = np.angle(v[1:] / v[:-1]) / np.diff(f)          # [rad/Hz]
    mag = np.where(np.isfinite(rate), np.abs(rate), 0.0)
    pad = np.concatenate([[0.0], mag, [0.0]])
    peak = (mag > np.pi / max_re_per_s) & (mag >= pad[:-2]) & (mag >= pad[2:])
    k = np.nonzero(peak)[0]
    if k.size == 0:
        return ()
    k = k[np.argsort(-mag[k], kind="stable")[:max_seeds]]
    dist = 2.0 * np.pi / mag[k]                                # the zero's |sigma| [1/s]
    z = 1j * np.pi * (f[k] + f[k + 1]) - np.sign(rate[k]) * dist
    limit = 4.0 * dist + 2.0 * np.pi * np.diff(f)[k]
    scale = float(np.median(np.abs(v[np.isfinite(v)]))) if np.any(np.isfinite(v)) else 1.0
    return polished_zeros(fun, z, limit, max_re_per_s, 1e-8 * scale, max_iter)


def polished_zeros(fun, seeds: np.ndarray, step_limit: np.ndarray, max_re_per_s: float,
                   max_abs: float, max_iter: int = 40, first_only: bool = False
                   ) -> tuple[complex, ...]:
    """Newton's method on an analytic ``fun`` from every seed at once (central-difference
    derivative, steps clipped to ``step_limit``); the iterates that converge (last step below
    1e-11 relative) with |Re z| <= ``max_re_per_s`` and |fun(z)| < ``max_abs``, sorted by
    imaginary part, duplicates merged; an iterate that leaves the strip |Re z| <= 2
    ``max_re_per_s`` is dropped. ``fun``: (m,) complex -> (m,) complex. ``first_only``:
    stop at the first iterate that converges (seeds that all aim at one zero)."""
    z = np.asarray(seeds, dtype=complex).copy()
    limit = np.broadcast_to(np.asarray(step_limit, dtype=float), z.shape)
    done = np.zeros(z.size, bool)
    gone = np.zeros(z.size, bool)
    with np.errstate(all="ignore"):
        for _ in range(max_iter):
            h = 1e-7 * (1.0 + np.abs(z))
            g = fun(np.concatenate([z, z + h, z - h]))
            g0, dg = g[:z.size], (g[z.size:2 * z.size] - g[2 * z.size:]) / (2 * h)
            step = np.where(np.abs(dg) > 0, g0 / np.where(dg == 0, 1.0, dg), 0.0)
            big = np.abs(step) > limit
            step = np.where(big, step / np.abs(step) * limit, step)
            z = np.where(done | gone, z, z - step)
            done |= np.abs(step) < 1e-11 * (1.0 + np.abs(z))
            gone |= ~np.isfinite(z) | (np.abs(z.real) > 2.0 * max_re_per_s)   # left the strip
            if np.all(done | gone) or (first_only and np.any(done & ~gone)):
                break
        ok = done & ~gone & (np.abs(z.real) <= max_re_per_s)
        if first_only and np.any(ok):
            ok &= np.arange(z.size) == np.argmax(ok)
        ok &= np.abs(fun(np.where(ok, z, 0.0))) < max_abs
    out: list[complex] = []
    for r in sorted(z[ok].tolist(), key=lambda c: c.imag):
        if all(abs(r - q) > 1e-7 * (1.0 + abs(q)) for q in out):
            out.append(complex(r))
    return tuple(out)
