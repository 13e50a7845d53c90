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
from dataclasses import dataclass

import numpy as np

from dfiglab import mat2
from dfiglab.frames import dq_to_sequence, sequence_to_dq
from dfiglab.response import FrequencyResponse

__all__ = ["FittedDevice", "fit_device"]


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
    """

    poles: np.ndarray
    residues: np.ndarray
    constant: np.ndarray
    f1_hz: float
    max_rel_error: float
    fit_band_dq_hz: tuple[float, float]
    non_passive_bands_ab_hz: tuple[tuple[float, float], ...] = ()
    label: str = ""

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
            for p, r in zip(self.poles, self.residues):
                out += r / (s - p)
                if p.imag != 0:
                    out += np.conj(r) / (s - np.conj(p))
        return out

    def axis_poles_ab_hz(self) -> tuple[float, ...]:
        return ()

    def open_loop_rhp_poles(self) -> int:
        return int(sum((1 if p.imag == 0 else 2) for p in self.poles if p.real > 0))

    def summary(self) -> dict:
        return {"n_poles": self.n_poles, "max_rel_error": self.max_rel_error,
                "fit_band_dq_hz": list(self.fit_band_dq_hz),
                "open_loop_rhp_poles": self.open_loop_rhp_poles(),
                "non_passive_bands_ab_hz": [list(b) for b in self.non_passive_bands_ab_hz],
                "method": "vector fitting (scikit-rf VectorFitting, parameter_type y)"}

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


def fit_device(response: FrequencyResponse, f1_hz: float = 50.0, n_poles: int = 10,
               label: str = "") -> FittedDevice:
    """Vector-fit a measured admittance (alpha-beta or dq frame) with ``n_poles`` poles.

    Parameters
    ----------
    response : the admittance [p.u.], at least ``n_poles`` distinct dq frequencies.
    f1_hz : fundamental frequency [Hz].
    n_poles : poles of the initial set: 2 real ones and (n_poles - 2)/2 complex pairs,
        log-spaced over the data band (4 <= n_poles <= 60, even).

    Returns
    -------
    FittedDevice with its fit error and non-passive bands.
    """
    import skrf
    from skrf.vectorFitting import VectorFitting

    if response.quantity != "admittance":
        raise ValueError(f"fit_device: expected an admittance, got a {response.quantity}")
    if not (isinstance(n_poles, int) and 4 <= n_poles <= 60 and n_poles % 2 == 0):
        raise ValueError(f"fit_device: n_poles {n_poles!r} must be an even integer in [4, 60]")
    fp, yp = _positive_dq(response, f1_hz)
    if fp.size < n_poles:
        raise ValueError(f"fit_device: {fp.size} distinct dq frequencies cannot fit "
                         f"{n_poles} poles")
    net = skrf.Network(frequency=skrf.Frequency.from_f(fp, unit="hz"),
                       s=skrf.network.y2s(yp, 1.0), z0=1.0)
    vf = VectorFitting(net)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")     # skrf's advice on pole counts, printed per fit
        vf.vector_fit(n_poles_real=2, n_poles_cmplx=(n_poles - 2) // 2, parameter_type="y",
                      fit_constant=True, fit_proportional=False, enforce_dc=False,
                      init_pole_spacing="log")
    poles = np.asarray(vf.poles, complex)
    residues = np.asarray(vf.residues, complex).reshape(2, 2, -1).transpose(2, 0, 1)
    constant = np.asarray(vf.constant_coeff, float).reshape(2, 2)
    dev = FittedDevice(poles, residues, constant, f1_hz, 0.0, (float(fp[0]), float(fp[-1])),
                       (), label)
    fit = dev.admittance_s(2j * np.pi * fp)
    err = float(np.abs(fit - yp).max() / np.abs(yp).max())
    # passivity of the fitted admittance on the data axis (alpha-beta frame, both signs)
    f_dq = np.unique(np.concatenate([-fp[::-1], fp]))
    y_ab = dq_to_sequence(dev.admittance_s(2j * np.pi * f_dq))
    herm = 0.5 * (y_ab + np.conj(np.swapaxes(y_ab, -1, -2)))
    tr = (herm[:, 0, 0] + herm[:, 1, 1]).real
    det = mat2.det(herm).real
    lam_min = 0.5 * tr - np.sqrt(np.maximum(0.25 * tr * tr - det, 0.0))
    bands = _bands(f_dq + f1_hz, lam_min < 0)
    return FittedDevice(poles, residues, constant, f1_hz, err, dev.fit_band_dq_hz, bands, label)
