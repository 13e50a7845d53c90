"""A rational model of a measured admittance by vector fitting, so measured data also yields
closed-loop poles.

The real dq admittance of a three-phase device is a real system, Y_dq(-j w) =
conj(Y_dq(j w)), so its data on dq frequencies f >= 0 (an alpha-beta scan gives dq
f - f_1; the part below f_1 is mirrored) is fitted as one 2x2 rational matrix with common
real poles and complex-conjugate pole pairs,

    Y_dq(s) = D + sum_k R_k / (s - p_k)   (+ conjugate terms for complex p_k),

by scikit-rf's :class:`skrf.vectorFitting.VectorFitting` (Gustavsen-Semlyen vector fitting
with relaxation, parameter type ``"y"``) [1]_. Unstable poles are flipped into the left half
plane by the algorithm, so the fitted device has no open-loop RHP pole (the same assumption as
for the data itself: a stable device was measured). The fit error on the data and the bands
where the fitted admittance is not passive (it delivers power: the negative-resistance bands
that matter for stability, an expected property of a controlled converter, not a fit defect)
are reported. The model is only as good as the band of the data: poles beyond it are not
measured.

References
----------
.. [1] B. Gustavsen and A. Semlyen, "Rational approximation of frequency domain responses
   by vector fitting," IEEE Trans. Power Delivery, vol. 14, no. 3, pp. 1052-1061, 1999.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, replace

import numpy as np

from dfiglab.core import mat2
from dfiglab.core.errors import AnalysisError
from dfiglab.core.frames import dq_to_sequence, sequence_to_dq
from dfiglab.core.response import FrequencyResponse

__all__ = ["FittedDevice", "fit_device", "FitError", "MAX_FIT_POINTS", "MAX_FIT_MAGNITUDE",
           "state_space", "passivity_crossings_hz"]

MAX_FIT_POINTS = 2000
"""Most frequencies a fit uses (evenly picked from more): bounds its time (a 200 000-row
table took over 400 s unbounded)."""
MIN_FIT_POINTS = 8
MAX_FIT_MAGNITUDE = 1e9
"""Largest |Y| [p.u.] a fit is attempted for."""
MAX_ITERATIONS = 50
"""Pole-relocation (and passivity-enforcement) iterations of scikit-rf, at most."""
PASSIVITY_TOL = 1e-9
"""min eig(Re Y) [p.u.] below which a model counts as not passive."""
PASSIVITY_CHANGE_REPORTED = 0.01
"""Relative change of the fit by passivity enforcement above which a band is reported."""


class FitError(AnalysisError):
    """A fit that cannot be made; one line naming the reason (CLI exit status 2)."""


@dataclass(frozen=True, eq=False)
class FittedDevice:
    """An analytic device from a rational fit: Y_dq(s) = D + sum_k R_k/(s - p_k) (+ conj).

    Parameters
    ----------
    poles : (m,) poles [rad/s], one per real pole or per complex pair (Im > 0).
    residues : (m, 2, 2) residues [p.u. rad/s].
    constant : (2, 2) real constant term D [p.u.].
    f1_hz : fundamental frequency [Hz] of the dq frame.
    max_rel_error : largest |Y_fit - Y_data| / max |Y_data| over the data.
    fit_band_dq_hz : dq band [Hz] of the data.
    non_passive_bands_ab_hz : alpha-beta bands [Hz] of the data axis where the fitted
        admittance's Hermitian part has a negative eigenvalue.
    form : ``y`` (the rational form is the admittance) or ``s`` (it is the scattering
        matrix S = (I - Y)(I + Y)^-1 at z0 = 1 p.u., passivity enforced; Y = (I + S)^-1 (I - S)).
    n_fit_points : frequencies the fit used.
    passivity_changes : (first, last dq Hz, largest relative change) of each band where
        passivity enforcement changed the fit by more than 1 %.
    passivity_method : how passivity was enforced ("" when it was not).
    passivity_changes_db : for each band of ``passivity_changes``, the largest change of an
        element's magnitude there [dB] (elements >= 1 % of the largest).
    passivity_max_change_db : the largest such change over all fitted frequencies [dB].
    passivity_bands_over_1db : (first, last dq Hz, largest dB) of each band where that
        change exceeds 1 dB.
    """

    poles: np.ndarray
    residues: np.ndarray
    constant: np.ndarray
    f1_hz: float
    max_rel_error: float
    fit_band_dq_hz: tuple[float, float]
    non_passive_bands_ab_hz: tuple[tuple[float, float], ...] = ()
    label: str = ""
    form: str = "y"
    n_fit_points: int = 0
    passivity_changes: tuple[tuple[float, float, float], ...] = ()
    passivity_method: str = ""
    passivity_changes_db: tuple[float, ...] = ()
    passivity_max_change_db: float = 0.0
    passivity_bands_over_1db: tuple[tuple[float, float, float], ...] = ()

    analytic = property(lambda self: True)
    frequency_range_ab_hz = property(lambda self: None)

    @property
    def n_poles(self) -> int:
        """Number of poles counting each complex pair twice."""
        return int(sum(1 if p.imag == 0 else 2 for p in self.poles))

    def admittance_s(self, s_dq: np.ndarray) -> np.ndarray:
        s = np.atleast_1d(np.asarray(s_dq, dtype=complex))[:, None, None]
        out = np.broadcast_to(self.constant.astype(complex), s.shape[:1] + (2, 2)).copy()
        with np.errstate(divide="ignore", invalid="ignore"):
            for p, r in zip(self.poles, self.residues):     # a few poles, each vectorised
                out += r / (s - p)
                if p.imag != 0:
                    out += np.conj(r) / (s - np.conj(p))
            if self.form == "s":
                eye = np.eye(2)
                out = np.linalg.solve(eye + out, eye - out)
        return out

    def axis_poles_ab_hz(self) -> tuple[float, ...]:
        return ()

    def near_axis_poles_ab(self, max_re_per_s: float) -> tuple[complex, ...] | None:
        """The fit's poles with |Re p| <= ``max_re_per_s`` [1/s] (each pair's both), in the
        alpha-beta frame (p + j w_1) [1/s]: those of the rational form for ``form = y``; None
        for ``form = s`` (Y's poles are the zeros of det(I + S), not located)."""
        if self.form == "s":
            return None
        w1 = 2j * np.pi * self.f1_hz
        both = [q for p in self.poles for q in ((p, np.conj(p)) if p.imag != 0 else (p,))]
        return tuple(complex(q) + w1 for q in both if abs(q.real) <= max_re_per_s)

    def open_loop_rhp_poles(self) -> int:
        """RHP poles of Y: those of the rational form for ``form = y``; for ``form = s`` a
        passive S gives a positive-real Y, which has none."""
        if self.form == "s":
            return 0
        return int(sum((1 if p.imag == 0 else 2) for p in self.poles if p.real > 0))

    def summary(self) -> dict:
        return {"n_poles": self.n_poles, "max_rel_error": self.max_rel_error,
                "fit_band_dq_hz": list(self.fit_band_dq_hz),
                "n_fit_points": self.n_fit_points,
                "open_loop_rhp_poles": self.open_loop_rhp_poles(),
                "non_passive_bands_ab_hz": [list(b) for b in self.non_passive_bands_ab_hz],
                "passivity_enforced": bool(self.passivity_method),
                "passivity_method": self.passivity_method,
                "passivity_changes_dq_hz": [list(c) for c in self.passivity_changes],
                "passivity_changes_db": list(self.passivity_changes_db),
                "passivity_max_change_db": self.passivity_max_change_db,
                "passivity_bands_over_1db_dq_hz": [list(c) for c in
                                                   self.passivity_bands_over_1db],
                "method": f"vector fitting (scikit-rf VectorFitting, parameter_type "
                          f"{self.form}" + (", passivity enforced)" if self.form == "s"
                                            else ")")}

    def describe(self) -> dict:
        return {"device": "fitted", "label": self.label, **self.summary()}


def _positive_dq(response: FrequencyResponse, f1_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """Data on dq frequencies > 0: f - f_1 of an alpha-beta table, negative ones mirrored."""
    if response.frame == "dq":
        f, y = response.f_hz, response.values
    else:
        f, y = response.f_hz - f1_hz, sequence_to_dq(response.values)
    f = np.asarray(f, float)
    pos = f > 0
    fp = np.concatenate([f[pos], -f[f < 0]])
    yp = np.concatenate([y[pos], np.conj(y[f < 0])])
    order = np.argsort(fp, kind="stable")
    fp, yp = fp[order], yp[order]
    keep = np.concatenate([[True], np.diff(fp) > 1e-9 * np.maximum(1.0, fp[1:])])
    return fp[keep], yp[keep]


def _bands(f: np.ndarray, bad: np.ndarray) -> tuple[tuple[float, float], ...]:
    """Contiguous runs of ``bad`` as (first, last) frequency pairs."""
    edges = np.diff(np.concatenate([[0], bad.astype(int), [0]]))
    starts, ends = np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0] - 1
    return tuple((float(f[a]), float(f[b])) for a, b in zip(starts, ends))


def _validate(response: FrequencyResponse, n_poles) -> None:
    if response.quantity != "admittance":
        raise FitError(f"fit: expected an admittance, got a {response.quantity}")
    if not (isinstance(n_poles, int) and 4 <= n_poles <= 60 and n_poles % 2 == 0):
        raise FitError(f"fit: n_poles {n_poles!r} must be an even integer in [4, 60]")
    v = np.asarray(response.values)
    if not np.all(np.isfinite(v)):
        raise FitError("fit: the data hold NaN or inf values")
    peak = float(np.abs(v).max()) if v.size else 0.0
    if peak == 0.0:
        raise FitError("fit: every value of the admittance is zero; there is nothing to fit")
    if peak > MAX_FIT_MAGNITUDE:
        raise FitError(f"fit: |Y| reaches {peak:.3g} p.u., beyond the {MAX_FIT_MAGNITUDE:g} p.u. "
                       "a fit is attempted for (the linear least squares would overflow)")


def _decimate(fp: np.ndarray, yp: np.ndarray, max_points: int):
    """At most ``max_points`` of the data, evenly spaced in index (ends kept)."""
    if fp.size <= max_points:
        return fp, yp
    k = np.unique(np.round(np.linspace(0, fp.size - 1, max_points)).astype(int))
    return fp[k], yp[k]


def _model_y(vf, kind: str, s: np.ndarray) -> np.ndarray:
    """The fitted model as an admittance at complex s [rad/s] (n, 2, 2)."""
    poles = np.asarray(vf.poles, complex)
    res = np.asarray(vf.residues, complex).reshape(2, 2, -1).transpose(2, 0, 1)
    const = np.asarray(vf.constant_coeff, float).reshape(2, 2)
    m = FittedDevice(poles, res, const, 50.0, 0.0, (0.0, 0.0)).admittance_s(s / 1.0)
    if kind == "y":
        return m
    eye = np.eye(2)
    return np.linalg.solve(eye + m, eye - m)           # Y = (I + S)^-1 (I - S), z0 = 1 p.u.


def _run_vf(fp, yp, n_poles: int, kind: str, enforce: bool):
    import skrf
    from skrf.vectorFitting import VectorFitting

    net = skrf.Network(frequency=skrf.Frequency.from_f(fp, unit="hz"),
                       s=skrf.network.y2s(yp, 1.0), z0=1.0)
    vf = VectorFitting(net)
    vf.max_iterations = MAX_ITERATIONS
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")     # skrf's advice on pole counts, printed per fit
        try:
            vf.vector_fit(n_poles_real=2, n_poles_cmplx=(n_poles - 2) // 2,
                          parameter_type=kind, fit_constant=True, fit_proportional=False,
                          enforce_dc=False, init_pole_spacing="log")
            before = _model_y(vf, kind, 2j * np.pi * fp) if enforce else None
            if enforce:
                vf.passivity_enforce(n_samples=int(np.clip(fp.size, 200, 1000)), f_max=float(fp[-1]),
                                     parameter_type="s")
                if not vf.is_passive(parameter_type="s"):
                    raise FitError(f"fit: passivity enforcement did not converge in "
                                   f"{MAX_ITERATIONS} iterations")
        except FitError:
            raise
        except Exception as exc:   # noqa: BLE001 - scikit-rf's numerical failures, named
            raise FitError(f"fit: vector fitting failed ({exc.__class__.__name__}: "
                           f"{str(exc).splitlines()[0][:160] if str(exc) else 'no message'})"
                           ) from None
    return vf, before


def _min_herm_eig(y: np.ndarray) -> np.ndarray:
    return np.linalg.eigvalsh(0.5 * (y + np.conj(np.swapaxes(y, -1, -2))))[:, 0]


def _device_of(vf, kind: str, f1_hz: float, fp_all: np.ndarray, label: str) -> FittedDevice:
    poles = np.asarray(vf.poles, complex)
    residues = np.asarray(vf.residues, complex).reshape(2, 2, -1).transpose(2, 0, 1)
    constant = np.asarray(vf.constant_coeff, float).reshape(2, 2)
    return FittedDevice(poles, residues, constant, f1_hz, 0.0,
                        (float(fp_all[0]), float(fp_all[-1])), (), label, kind)


def fit_device(response: FrequencyResponse, f1_hz: float = 50.0, n_poles: int = 10,
               label: str = "", enforce_passivity: bool = False,
               max_points: int | None = None) -> FittedDevice:
    """Vector-fit a measured admittance (alpha-beta or dq frame) with ``n_poles`` poles.

    Parameters
    ----------
    response : the admittance [p.u.], at least ``n_poles`` distinct dq frequencies.
    f1_hz : fundamental frequency [Hz].
    n_poles : poles of the initial set: 2 real ones and (n_poles - 2)/2 complex pairs,
        log-spaced over the data band (4 <= n_poles <= 60, even).
    enforce_passivity : fit the scattering form S = (I - Y)(I + Y)^-1 (z0 = 1 p.u.) and make
        it passive (sigma_max(S) <= 1 <=> Y + Y^H >= 0) by scikit-rf's singular-value
        perturbation, for a side that must be passive (a network); the frequencies where
        enforcement changed the fit, and by how much, are reported
        (``passivity_changes``). A controlled converter is not passive: do not enforce it.
    max_points : the fit uses at most this many frequencies (evenly picked; default
        :data:`MAX_FIT_POINTS`), so its time is bounded; the error is reported on all data.

    Returns
    -------
    FittedDevice with its fit error and non-passive bands.

    Raises
    ------
    FitError : (one line, exit status 2 from the CLI) for too few frequencies, all-zero or
        non-finite data, values beyond :data:`MAX_FIT_MAGNITUDE`, a bad ``n_poles``, or a
        failure inside the vector fitting.
    """
    _validate(response, n_poles)
    max_points = MAX_FIT_POINTS if max_points is None else int(max_points)
    fp_all, yp_all = _positive_dq(response, f1_hz)
    if fp_all.size < max(n_poles, MIN_FIT_POINTS):
        raise FitError(f"fit: {fp_all.size} distinct dq frequencies cannot fit {n_poles} poles "
                       f"(at least {max(n_poles, MIN_FIT_POINTS)} are needed)")
    fp, yp = _decimate(fp_all, yp_all, max_points)
    kind = "s" if enforce_passivity else "y"
    vf, before = _run_vf(fp, yp, n_poles, kind, enforce_passivity)
    dev = _device_of(vf, kind, f1_hz, fp_all, label)
    method = "scikit-rf passivity_enforce" if enforce_passivity else ""
    if enforce_passivity:
        # scikit-rf's own test can miss violations (it passed a model with sigma_max(S) =
        # 1.05 here, and left -0.04 p.u. on an EMT scan): check on a dense axis over all
        # frequencies and, if needed, perturb the residues of the Y-form fit instead
        nu = float(np.min(_min_herm_eig(dev.admittance_s(2j * np.pi * _dense_axis(dev, fp)))))
        cross = passivity_crossings_hz(dev)
        if nu < -PASSIVITY_TOL or cross is None or _violated_between(dev, cross):
            vf, _ = _run_vf(fp, yp, n_poles, "y", False)
            dev = _device_of(vf, "y", f1_hz, fp_all, label)
            before = dev.admittance_s(2j * np.pi * fp)
            dev, n_it = _residue_perturbation(dev, fp, yp)
            method = (f"residue perturbation ({n_it} iteration(s); scikit-rf's "
                      f"passivity_enforce left min eig(Re Y) = {nu:.3g} p.u.)")
    fit = dev.admittance_s(2j * np.pi * fp_all)
    if not np.all(np.isfinite(fit)):
        raise FitError("fit: the fitted model is not finite on the data axis (a pole on it)")
    err = float(np.abs(fit - yp_all).max() / np.abs(yp_all).max())
    changes: tuple = ()
    changes_db: tuple = ()
    over_1db: tuple = ()
    max_db = 0.0
    if before is not None:
        after = dev.admittance_s(2j * np.pi * fp)
        rel = (np.abs(after - before).reshape(fp.size, -1).max(axis=1)
               / np.maximum(np.abs(before).reshape(fp.size, -1).max(axis=1), 1e-300))
        changes = tuple((a, b, float(rel[(fp >= a) & (fp <= b)].max()))
                        for a, b in _bands(fp, rel > PASSIVITY_CHANGE_REPORTED))
        db = _db_change(before, after)
        changes_db = tuple(float(db[(fp >= a) & (fp <= b)].max()) for a, b, _ in changes)
        max_db = float(db.max()) if db.size else 0.0
        over_1db = tuple((a, b, float(db[(fp >= a) & (fp <= b)].max()))
                         for a, b in _bands(fp, db > 1.0))
    poles, residues, constant, kind = dev.poles, dev.residues, dev.constant, dev.form
    # passivity of the fitted admittance on the data axis (alpha-beta frame, both signs)
    f_dq = np.unique(np.concatenate([-fp[::-1], fp]))
    y_ab = dq_to_sequence(dev.admittance_s(2j * np.pi * f_dq))
    herm = 0.5 * (y_ab + np.conj(np.swapaxes(y_ab, -1, -2)))
    tr = (herm[:, 0, 0] + herm[:, 1, 1]).real
    det = mat2.det(herm).real
    lam_min = 0.5 * tr - np.sqrt(np.maximum(0.25 * tr * tr - det, 0.0))
    bands = _bands(f_dq + f1_hz, lam_min < 0)
    return FittedDevice(poles, residues, constant, f1_hz, err, dev.fit_band_dq_hz, bands, label,
                        kind, int(fp.size), changes, method, changes_db, max_db, over_1db)


def _db_change(before: np.ndarray, after: np.ndarray) -> np.ndarray:
    """Per frequency, the largest |20 log10(|after_ij| / |before_ij|)| [dB] over the
    elements at least 1 % of the largest |before| there (n,)."""
    b, a = np.abs(before).reshape(before.shape[0], -1), np.abs(after).reshape(after.shape[0], -1)
    big = b >= 0.01 * b.max(axis=1, keepdims=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        db = np.abs(20.0 * np.log10(np.where(big, a, 1.0) / np.where(big, b, 1.0)))
    return np.where(np.isfinite(db), db, 0.0).max(axis=1)


DENSE_TOP = 100.0
"""The passivity check runs to this many times the top of the data band (and at infinity)."""
MAX_PERTURBATION_ITERATIONS = 30
PERTURBATION_MARGIN = 1e-4
"""Residue perturbation asks for min eig(Re Y) >= this x max |Y_data| at the sampled
violations, so that the dips between samples close too."""


def state_space(dev: FittedDevice) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Real (A, B, C, D) of the fitted admittance, Y(s) = D + C (s I - A)^-1 B: 2 states per
    real pole (A = p I, B = I, C = R), 4 per complex pair (A = [[s I, w I], [-w I, s I]],
    B = [2 I; 0], C = [Re R, Im R]); an S-form fit as Y = 2 (I + S)^-1 - I."""
    eye = np.eye(2)
    n = sum(2 if p.imag == 0 else 4 for p in dev.poles)
    a, b, c = np.zeros((n, n)), np.zeros((n, 2)), np.zeros((2, n))
    k = 0
    for p, r in zip(dev.poles, dev.residues):
        if p.imag == 0:
            a[k:k + 2, k:k + 2], b[k:k + 2], c[:, k:k + 2] = p.real * eye, eye, r.real
            k += 2
        else:
            a[k:k + 4, k:k + 4] = np.block([[p.real * eye, p.imag * eye],
                                            [-p.imag * eye, p.real * eye]])
            b[k:k + 2] = 2 * eye
            c[:, k:k + 4] = np.hstack([r.real, r.imag])
            k += 4
    d = np.asarray(dev.constant, float)
    if dev.form == "s":
        e_inv = np.linalg.inv(eye + d)
        a, b, c, d = a - b @ e_inv @ c, b @ e_inv, -2 * e_inv @ c, 2 * e_inv - eye
    return a, b, c, d


def passivity_crossings_hz(dev: FittedDevice) -> np.ndarray | None:
    """dq frequencies [Hz] >= 0 where an eigenvalue of Y(j w) + Y(j w)^H crosses zero: the
    imaginary eigenvalues of the Hamiltonian matrix of Y(s) + Y(-s)^T; None when
    D + D^T is not positive definite (not passive at infinity)."""
    a, b, c, d = state_space(dev)
    r = d + d.T
    if np.linalg.eigvalsh(r)[0] <= 0:
        return None
    r_inv = np.linalg.inv(r)
    h = np.block([[a - b @ r_inv @ c, b @ r_inv @ b.T],
                  [-c.T @ r_inv @ c, -a.T + c.T @ r_inv @ b.T]])
    lam = np.linalg.eigvals(h)
    im = lam[np.abs(lam.real) <= 1e-8 * np.maximum(1.0, np.abs(lam))]
    return np.unique(np.abs(im.imag)) / (2 * np.pi)


def _dense_axis(dev: FittedDevice, fp: np.ndarray) -> np.ndarray:
    """dq frequencies [Hz] >= 0 for the passivity check: dense over the data, log-spaced to
    :data:`DENSE_TOP` x its top, around every pole's resonance +- 3 |Re p|, and 41 points
    in every band between the Hamiltonian's crossings (where violations are)."""
    top = float(fp[-1])
    parts = [np.linspace(0.0, 1.5 * top, 8 * fp.size),
             np.geomspace(1.5 * top, DENSE_TOP * top, 400)]
    for p in dev.poles:
        if p.imag:
            w, d = abs(p.imag) / (2 * np.pi), 3 * abs(p.real) / (2 * np.pi)
            parts.append(np.linspace(max(0.0, w - d), w + d, 61))
    cross = passivity_crossings_hz(dev)
    if cross is not None and cross.size:
        edges = np.concatenate([[0.0], cross, [2 * cross[-1] + top]])
        parts += [np.linspace(lo, hi, 41) for lo, hi in zip(edges[:-1], edges[1:])]
    return np.unique(np.concatenate(parts))


def _basis(dev: FittedDevice, s: np.ndarray) -> np.ndarray:
    """(n, n_par, 2, 2): dY/dx at ``s`` for x = (D (4), then per pole Re R (4) and, for a
    complex pair, Im R (4)); Y is linear in x with the poles fixed."""
    cols = []
    e = np.eye(4).reshape(4, 2, 2)
    for k in range(4):
        cols.append(np.broadcast_to(e[k], s.shape + (2, 2)).astype(complex))
    for p in dev.poles:
        if p.imag == 0:
            g = 1.0 / (s - p.real)
            cols += [g[:, None, None] * e[k] for k in range(4)]
        else:
            g1, g2 = 1.0 / (s - p), 1.0 / (s - np.conj(p))
            cols += [(g1 + g2)[:, None, None] * e[k] for k in range(4)]          # Re R
            cols += [(1j * (g1 - g2))[:, None, None] * e[k] for k in range(4)]   # Im R
    return np.stack(cols, axis=1)


def _apply(dev: FittedDevice, x: np.ndarray) -> FittedDevice:
    const = dev.constant + x[:4].reshape(2, 2)
    res = dev.residues.copy()
    k = 4
    for i, p in enumerate(dev.poles):
        res[i] = res[i] + x[k:k + 4].reshape(2, 2)
        k += 4
        if p.imag != 0:
            res[i] = res[i] + 1j * x[k:k + 4].reshape(2, 2)
            k += 4
    return replace(dev, constant=const, residues=res)


def _residue_perturbation(dev: FittedDevice, fp: np.ndarray, yp: np.ndarray
                          ) -> tuple[FittedDevice, int]:
    """Make a Y-form fit passive at every frequency (dense axis and infinity) by the
    smallest weighted change of D and the residues, the poles kept (Gustavsen's residue
    perturbation): minimise sum_f ||dY(f)||_F^2 / ||Y_data(f)||_F^2 subject to
    u^H Re(dY(f_v)) u >= margin - lambda at every violation (eigenvector u of
    lambda_min(Re Y(f_v)) < margin), the constraints kept and refined until the dense
    check passes (at most :data:`MAX_PERTURBATION_ITERATIONS`)."""
    phi = _basis(dev, 2j * np.pi * fp)                              # (n, m, 2, 2)
    w = 1.0 / np.maximum(np.linalg.norm(yp, axis=(1, 2)), 1e-12) ** 2
    flat = phi.reshape(fp.size, phi.shape[1], 4)
    q = np.einsum("n,nia,nja->ij", w, np.conj(flat), flat).real
    q = q + 1e-10 * np.trace(q) / q.shape[0] * np.eye(q.shape[0])
    chol = np.linalg.cholesky(q)                                    # q = L L^T
    margin = PERTURBATION_MARGIN * float(np.abs(yp).max())
    rows: list[np.ndarray] = []
    rhs: list[float] = []
    x = np.zeros(q.shape[0])
    cur = dev
    for it in range(1, MAX_PERTURBATION_ITERATIONS + 1):
        f = _dense_axis(cur, fp)
        h = cur.admittance_s(2j * np.pi * f)
        h = 0.5 * (h + np.conj(np.swapaxes(h, 1, 2)))
        lam, vec = np.linalg.eigh(h)
        lam_inf, vec_inf = np.linalg.eigh(0.5 * (cur.constant + cur.constant.T))
        if lam[:, 0].min() >= -PASSIVITY_TOL and lam_inf[0] > 0:
            cross = passivity_crossings_hz(cur)
            if cross is not None and not _violated_between(cur, cross):
                return cur, it - 1
        bad = _constraint_points(lam[:, 0] < margin, lam[:, 0])
        ph = _basis(dev, 2j * np.pi * f[bad])
        for j, kf in enumerate(bad):
            for e in range(2):
                if lam[kf, e] < margin:
                    u = vec[kf, :, e]
                    g = np.einsum("a,mab,b->m", np.conj(u), ph[j], u).real
                    rows.append(g)
                    rhs.append(margin - lam[kf, e] + float(g @ x))
        for e in range(2):
            if lam_inf[e] < margin:
                u = vec_inf[:, e]
                g = np.zeros(q.shape[0])
                g[:4] = np.outer(u, u).ravel()
                rows.append(g)
                rhs.append(margin - lam_inf[e] + float(g @ x))
        x = _least_distance(chol, np.array(rows), np.array(rhs))
        cur = _apply(dev, x)
    raise FitError(f"fit: passivity enforcement (residue perturbation) did not converge in "
                   f"{MAX_PERTURBATION_ITERATIONS} iterations")


def _constraint_points(bad: np.ndarray, lam: np.ndarray, per_band: int = 8) -> np.ndarray:
    """Indices where constraints go: in each run of ``bad`` its worst point and at most
    ``per_band`` evenly spread ones (bounds the constraints per iteration)."""
    edges = np.diff(np.concatenate([[0], bad.astype(int), [0]]))
    out = []
    for a, b in zip(np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0]):
        idx = np.arange(a, b)
        pick = idx[np.unique(np.round(np.linspace(0, idx.size - 1, min(per_band, idx.size)))
                             .astype(int))]
        out.append(np.union1d(pick, [a + int(np.argmin(lam[a:b]))]))
    return np.concatenate(out) if out else np.zeros(0, int)


def _violated_between(dev: FittedDevice, cross: np.ndarray) -> bool:
    """Whether min eig(Re Y) < 0 at the middle of a band between crossings (the model is
    passive at infinity; between crossings the sign of the eigenvalue is fixed)."""
    if not cross.size:
        return False
    edges = np.concatenate([[0.0], cross, [2 * cross[-1] + 1.0]])
    mid = 0.5 * (edges[:-1] + edges[1:])
    return bool(np.min(_min_herm_eig(dev.admittance_s(2j * np.pi * mid))) < -PASSIVITY_TOL)


def _least_distance(chol: np.ndarray, g: np.ndarray, h: np.ndarray) -> np.ndarray:
    """argmin x^T L L^T x subject to g x >= h, as the least-distance problem in y = L^T x
    solved by non-negative least squares (Lawson and Hanson, ch. 23)."""
    from scipy.linalg import solve_triangular
    from scipy.optimize import nnls

    e = solve_triangular(chol, g.T, lower=True).T                   # g x = e y
    scale = max(float(np.abs(h).max()), 1e-300)
    a = np.vstack([e.T, h[None, :] / scale])
    b = np.zeros(a.shape[0])
    b[-1] = 1.0
    u, _ = nnls(a, b, maxiter=50 * a.shape[1])
    r = a @ u - b
    if abs(r[-1]) < 1e-14:
        raise FitError("fit: passivity enforcement (residue perturbation): the constraints "
                       "have no solution with these poles")
    y = -r[:-1] / r[-1] * scale
    return solve_triangular(chol.T, y, lower=False)
