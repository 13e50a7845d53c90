"""Linearised continuous-time state-space model of the DFIG + RSC + PLL (+ grid) system.

The same small-signal system as the impedance model of eqs. (1)-(8) of [1]_ (and as the
EMT plant, docs/simulator.md), assembled *analytically* from blocks in the
stator-voltage-oriented dq frame (V_sq0 = 0), motor convention, p.u. with time in seconds:

* plant (eqs. (1)-(2)), states ``psi_t`` (2), ``psi_r`` (2), ``psi_t = psi_s + l_g i_s``::

      d psi_t/dt = v_g - (R_s + R_g) i_s - j w1 psi_t
      d psi_r/dt = v_r - R_r i_r - j w_sl psi_r
      v_s = v_g - R_g i_s - l_g (d/dt + j w1) i_s

  (R_s only with ``model.include_stator_resistance``, as in the analytical model; without
  a grid, l_g = R_g = 0, ``psi_t = psi_s`` and the input is the PCC voltage v_s);
* SRF-PLL (eq. (7)), states ``theta``, ``x_pll``: ``v_sq^c = v_sq - V_sd0 theta``,
  ``theta' = K_p v_sq^c + x``, ``x' = K_i v_sq^c``;
* reshaping branch (eqs. (11)-(14)), ``g = k(s) v_sq^c``: gz1 two states, gz2 one, ideal
  none (its k(s) = (K_p s + K_i)/s^2 is the PLL's own, so ``g = theta`` exactly);
* current PI (eq. (5)), states ``xi``: ``e = -(i_r^c + [-I_rq0; I_rd0] g)`` with
  ``i_r^c = i_r + theta [I_rq0; -I_rd0]``, ``u = K_p e + xi``, ``xi' = K_i e``, rotated back
  ``v_rot = u + theta [-V_rq0; V_rd0]`` (eq. (6));
* delay G_d: the [n/n] Pade approximation of exp(-1.5 T_s s), n = ``converter.pade_order``,
  per axis (2n states, :mod:`dfiglab.core.pade`).

Blocks are joined by :func:`connect` (algebraic loops solved exactly). The transfer
function of :func:`device_model` from v_s to i_s equals Y_dq of eq. (8) with
``converter.delay_model = "pade"`` (tests/modal/test_statespace.py, to 1e-9), and the eigenvalues
of :func:`closed_loop_model` are the zeros of det(I + Y Z_g) (dfiglab.stability.poles) plus, with
R_s = R_g = 0, the stator-flux mode at dq +-j w1 that cancels in det(I + Y Z_g)
(docs/modes.md).

Not representable here (refused with a ParameterError naming the field):
``converter.hold_model = "sampled"`` (x/sinh x is not rational) and
``pll.discretization = "sampled"``; the sampled controller is :mod:`dfiglab.modal.discrete`.
The grid-side converter (``gsc.enabled``) is the blocks of :mod:`dfiglab.modal.gsc_statespace`
(its turbine plant replaces :func:`plant_block`; ``gsc.q_control = ac_voltage`` refused).

References
----------
.. [1] X. Xiong et al., "Impedance Reshaping Method of DFIG System Based on Compensating
   Rotor Current Dynamic to Eliminate PLL Influence."
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from dfiglab.core.display import ResultDisplay
from dfiglab.core.pade import pade_statespace
from dfiglab.devices.device import device_methods, device_name, device_parts
from dfiglab.devices.gsc import GscDevice
from dfiglab.devices.operating import OperatingPoint, operating_point
from dfiglab.devices.system import build_system, grid_of, system_case
from dfiglab.grids.elements import SeriesBranch, UnsupportedElementError
from dfiglab.grids.grid import Grid
from dfiglab.params import Case, ParameterError
from dfiglab.params.pll_registry import pll_type, types_with

__all__ = ["STATE_GROUPS", "Block", "LinearModel", "connect", "device_model",
           "closed_loop_model", "plant_block", "model_options"]

STATE_GROUPS: tuple[str, ...] = ("machine", "current_loop", "pll", "delay", "reshaping", "grid",
                                 "outer_loop", "drive_train", "gsc")
"""Groups of states for participation sums. A series R-L grid has no state of its own (its
flux is part of ``psi_t = psi_s + l_g i_s``); a series capacitor adds v_c to "grid"."""

J = np.array([[0.0, -1.0], [1.0, 0.0]])
I2 = np.eye(2)


@dataclass(frozen=True)
class Block:
    """One linear block ``x' = A x + B u``, ``y = C x + D u`` with named signals."""

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: np.ndarray
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    group: str
    state_groups: tuple[str, ...] = ()

    @property
    def groups(self) -> tuple[str, ...]:
        """Group of each state (``state_groups`` when given, else ``group`` for all)."""
        return self.state_groups or tuple(self.group for _ in self.states)

    def __post_init__(self) -> None:
        n, m, p = len(self.states), len(self.inputs), len(self.outputs)
        for name, arr, shape in (("a", self.a, (n, n)), ("b", self.b, (n, m)),
                                 ("c", self.c, (p, n)), ("d", self.d, (p, m))):
            if np.shape(arr) != shape:
                raise ValueError(f"block {self.group}: {name} has shape {np.shape(arr)}, "
                                 f"expected {shape}")


@dataclass(frozen=True, repr=False)
class LinearModel(ResultDisplay):
    """A continuous-time state-space model ``x' = A x + B u``, ``y = C x + D u``.

    Shapes: a (n, n), b (n, m), c (p, n), d (p, m); time in seconds, signals in p.u. (dq,
    deviations from the operating point). ``groups[k]`` is the :data:`STATE_GROUPS` entry
    of state k; ``options`` records the model options used (see :func:`model_options`).
    """

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: np.ndarray
    states: tuple[str, ...]
    groups: tuple[str, ...]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    options: dict
    operating_point: OperatingPoint

    @property
    def n_states(self) -> int:
        return len(self.states)

    def transfer_s(self, s: np.ndarray) -> np.ndarray:
        """C (s I - A)^-1 B + D at complex s [rad/s]: an (n_s, p, m) stack (vectorised)."""
        s = np.atleast_1d(np.asarray(s, dtype=complex))
        n = self.n_states
        lhs = s[:, None, None] * np.eye(n)[None] - self.a[None]
        x = np.linalg.solve(lhs, np.broadcast_to(self.b, (s.size,) + self.b.shape))
        return self.c[None] @ x + self.d[None]

    def select(self, outputs: tuple[str, ...], inputs: tuple[str, ...]) -> LinearModel:
        """The same states with a subset of the outputs and inputs (by name)."""
        oi = [self.outputs.index(o) for o in outputs]
        ii = [self.inputs.index(i) for i in inputs]
        return LinearModel(self.a, self.b[:, ii], self.c[oi], self.d[np.ix_(oi, ii)],
                           self.states, self.groups, tuple(inputs), tuple(outputs),
                           self.options, self.operating_point)


def connect(blocks: list[Block], external: tuple[str, ...], outputs: tuple[str, ...]
            ) -> tuple[np.ndarray, ...]:
    """Join blocks: every block input is the block output (or ``external`` input) of the
    same name. Solves the algebraic loop ``y = C x + D (K y + E w)`` exactly.

    Returns (A, B, C, D, states, groups) with B over ``external`` and C over ``outputs``.
    """
    a = _blockdiag([b.a for b in blocks])
    bb = _blockdiag([b.b for b in blocks])
    cc = _blockdiag([b.c for b in blocks])
    dd = _blockdiag([b.d for b in blocks])
    ys = [o for b in blocks for o in b.outputs]
    us = [i for b in blocks for i in b.inputs]
    if len(set(ys)) != len(ys):
        raise ValueError("connect: output names are not unique")
    k = np.zeros((len(us), len(ys)))
    e = np.zeros((len(us), len(external)))
    for row, name in enumerate(us):
        if name in external:
            e[row, external.index(name)] = 1.0
        elif name in ys:
            k[row, ys.index(name)] = 1.0
        else:
            raise ValueError(f"connect: input {name!r} is not connected")
    m = np.linalg.inv(np.eye(len(ys)) - dd @ k)
    a_cl = a + bb @ k @ m @ cc
    b_cl = bb @ k @ m @ dd @ e + bb @ e
    sel = np.zeros((len(outputs), len(ys)))
    for row, name in enumerate(outputs):
        sel[row, ys.index(name)] = 1.0
    states = tuple(s for b in blocks for s in b.states)
    groups = tuple(g for b in blocks for g in b.groups)
    return a_cl, b_cl, sel @ m @ cc, sel @ m @ dd @ e, states, groups


def _blockdiag(mats: list[np.ndarray]) -> np.ndarray:
    rows = sum(m.shape[0] for m in mats)
    cols = sum(m.shape[1] for m in mats)
    out = np.zeros((rows, cols))
    r = c = 0
    for m in mats:
        out[r:r + m.shape[0], c:c + m.shape[1]] = m
        r, c = r + m.shape[0], c + m.shape[1]
    return out


def _dq(name: str) -> tuple[str, str]:
    return f"{name}_d", f"{name}_q"


def plant_block(case: Case, with_grid: bool, r_s: float | None = None,
                grid: SeriesBranch | None = None) -> Block:
    """Machine (+ series grid) of eqs. (1)-(2), states psi_t (or psi_s), psi_r and, with a
    series capacitor, its voltage v_c (group "grid")::

        d psi_t/dt = v_g - v_c - (R_s + R_g) i_s - j w1 psi_t
        d v_c/dt   = i_s / C - j w1 v_c

    Inputs (v_g or v_s, v_r); outputs (i_s, i_r) and, with the grid, the PCC voltage v_s.
    ``r_s`` defaults to the analytical model's choice (``model.include_stator_resistance``);
    ``grid`` is the grid element's :meth:`~dfiglab.grids.grid.Grid.series_branch` (default the
    case's grid element's).
    """
    m = case.machine
    wb = case.bases.omega_rad_s
    l_s, l_r, l_m = m.l_s_pu / wb, m.l_r_pu / wb, m.l_m_pu / wb
    if r_s is None:
        r_s = m.r_s_pu if case.model.include_stator_resistance else 0.0
    if with_grid and grid is None:
        grid = grid_of(case).series_branch("state space")
    r_g, l_g = (grid.r_pu, grid.l_pu_s) if with_grid else (0.0, 0.0)
    e = grid.c_inv_pu_per_s if with_grid else 0.0
    n = 6 if e > 0 else 4
    lt = l_s + l_g
    det = lt * l_r - l_m**2
    c11, c12, c22 = l_r / det, -l_m / det, lt / det
    w1, wsl = case.omega1, 2 * np.pi * m.slip_frequency_hz
    # i_s = c11 psi_t + c12 psi_r, i_r = c12 psi_t + c22 psi_r (v_c columns zero)
    ci_s = np.zeros((2, n))
    ci_r = np.zeros((2, n))
    ci_s[:, :4] = np.hstack([c11 * I2, c12 * I2])
    ci_r[:, :4] = np.hstack([c12 * I2, c22 * I2])
    a = np.zeros((n, n))
    a[0:2] = -(r_s + r_g) * ci_s
    a[0:2, 0:2] -= w1 * J
    a[2:4] = -m.r_r_pu * ci_r
    a[2:4, 2:4] -= wsl * J
    if e > 0:
        a[0:2, 4:6] = -I2
        a[4:6] = e * ci_s
        a[4:6, 4:6] -= w1 * J
    b = np.zeros((n, 4))                                    # inputs (v_g, v_r)
    b[0:2, 0:2] = I2
    b[2:4, 2:4] = I2
    c = np.vstack([ci_s, ci_r])
    d = np.zeros((4, 4))
    outputs = _dq("i_s") + _dq("i_r")
    if with_grid:
        # v_s = v_g - v_c - R_g i_s - l_g (c11 dpsi_t + c12 dpsi_r) - l_g w1 J i_s
        c_vc = np.zeros((2, n))
        if e > 0:
            c_vc[:, 4:6] = I2
        c = np.vstack([c, -c_vc - r_g * ci_s - l_g * ci_s @ a - l_g * w1 * J @ ci_s])
        d = np.vstack([d, np.hstack([I2, np.zeros((2, 2))]) - l_g * ci_s @ b])
        outputs = outputs + _dq("v_s")
    flux = "psi_t" if with_grid else "psi_s"
    inputs = (_dq("v_g") if with_grid else _dq("v_s")) + _dq("v_r")
    states = _dq(flux) + _dq("psi_r") + (_dq("v_c") if e > 0 else ())
    groups = ("machine",) * 4 + ("grid",) * (n - 4)
    return Block(a, b, c, d, states, inputs, outputs, "machine", groups)


def _pll_block(case: Case, op: OperatingPoint) -> Block:
    kp, ki = case.pll_gains
    v = op.v_sd0
    c = np.array([[1.0, 0.0], [-v, 0.0]])
    d = np.array([[0.0, 0.0], [0.0, 1.0]])
    if ki == 0.0:
        # P-only PLL: no integrator state (x' = 0 would be a decoupled eigenvalue at 0)
        return Block(np.array([[-kp * v]]), np.array([[0.0, kp]]), c[:, :1], d,
                     ("theta_pll",), _dq("v_s"), ("theta", "v_sq_c"), "pll")
    a = np.array([[-kp * v, 1.0], [-ki * v, 0.0]])
    b = np.array([[0.0, kp], [0.0, ki]])
    return Block(a, b, c, d, ("theta_pll", "x_pll"), _dq("v_s"), ("theta", "v_sq_c"), "pll")


def _reshaping_block(case: Case, mode: str) -> Block | None:
    kp, ki = case.pll_gains
    r = case.reshaping
    w = 2 * np.pi * r.hpf_cutoff_hz
    ins = ("v_sq_c", "theta")
    if mode == "none":
        return None
    if mode == "ideal":       # eq. (11): k(s) = (K_p s + K_i)/s^2, the PLL's own loop: g = theta
        return Block(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((1, 0)),
                     np.array([[0.0, 1.0]]), (), ins, ("g",), "reshaping")
    if mode == "gz1":         # eq. (12): A (K_p s + K_i)/(s^2 + w s/Q + w^2)
        a = np.array([[-w / r.hpf_q, -w * w], [1.0, 0.0]])
        b = np.array([[1.0, 0.0], [0.0, 0.0]])
        c = np.array([[r.hpf_gain * kp, r.hpf_gain * ki]])
        return Block(a, b, c, np.zeros((1, 2)), ("gz1_x1", "gz1_x2"), ins, ("g",), "reshaping")
    if mode == "gz2":         # eq. (14): K_p/(s + w)
        return Block(np.array([[-w]]), np.array([[1.0, 0.0]]), np.array([[kp]]),
                     np.zeros((1, 2)), ("gz2_x",), ins, ("g",), "reshaping")
    raise ParameterError(f"reshaping.mode: {mode!r} is not one of none, ideal, gz1, gz2")


def _current_block(case: Case, op: OperatingPoint, with_g: bool, out: str,
                   with_ref: bool = False) -> Block:
    kp, ki = case.current_pi_gains
    # e = -(i_r + theta [I_rq0; -I_rd0] + g [-I_rq0; I_rd0]), columns (i_rd, i_rq, theta, g)
    de = -np.array([[1.0, 0.0, op.i_rq0, -op.i_rq0], [0.0, 1.0, -op.i_rd0, op.i_rd0]])
    if not with_g:
        de = de[:, :3]
    if with_ref:           # + i_ref of the outer loops (dfiglab.devices.outer_loops, docs/turbine.md)
        de = np.hstack([de, I2])
    rot = np.zeros((2, de.shape[1]))
    rot[:, 2] = [-op.v_rq0, op.v_rd0]          # e^{j theta} u = u + j theta V_r0 (eq. (6))
    inputs = _dq("i_r") + ("theta",) + (("g",) if with_g else ()) + (_dq("i_ref") if with_ref
                                                                     else ())
    if case.current_control.decoupling != "none":   # feed-forward (dfiglab.devices.decoupling, eq. F1)
        from dfiglab.devices.decoupling import feed_forward_matrices
        f_i, f_v = feed_forward_matrices(case)
        ff = np.zeros((2, de.shape[1] + 2))          # + columns (v_s_d, v_s_q)
        ff[:, 0:2] = f_i                             # F_i i_r^c, F_v v_s^c (PLL frame)
        ff[:, 2] = f_i @ [op.i_rq0, -op.i_rd0] + f_v @ [op.v_sq0, -op.v_sd0]
        ff[:, -2:] = f_v                             # on the sample v_s(t_k^-) (eq. (F2'))
        de, rot = np.hstack([de, np.zeros((2, 2))]), np.hstack([rot, np.zeros((2, 2))])
        rot = rot + ff
        inputs = inputs + _dq("v_s_sample")
    if ki == 0.0:
        # P control: no integrator states (they would be decoupled eigenvalues at 0)
        return Block(np.zeros((0, 0)), np.zeros((0, de.shape[1])), np.zeros((2, 0)),
                     kp * de + rot, (), inputs, _dq(out), "current_loop")
    return Block(np.zeros((2, 2)), ki * de, I2.copy(), kp * de + rot,
                 ("xi_d", "xi_q"), inputs, _dq(out), "current_loop")


def _delay_block(case: Case) -> Block | None:
    tau = case.converter.delay_s
    if tau == 0.0:
        return None
    n = case.converter.pade_order
    a1, b1, c1, d1 = pade_statespace(tau, n)
    a, b = np.kron(I2, a1), np.kron(I2, b1)
    c, d = np.kron(I2, c1), d1 * I2
    states = tuple(f"delay_{ax}{k + 1}" for ax in "dq" for k in range(n))
    return Block(a, b, c, d, states, _dq("v_rot"), _dq("v_r"), "delay")


def _sample_block(case: Case, parts: tuple, converter_output: str) -> Block | None:
    """The decoupling's PCC-voltage sample v_s(t_k^-) of eq. (F2')
    (:func:`dfiglab.devices.decoupling.sample_block_matrices`) from v_s and the converter's
    delayed output, behind the grid inductance of the system's device; None without it."""
    if case.current_control.decoupling == "none":
        return None
    from dfiglab.devices.decoupling import sample_block_matrices, sample_inductance
    from dfiglab.devices.drive_train import DriveTrainDFIGDevice
    dev = next((d for d in parts if isinstance(d, DriveTrainDFIGDevice)), None)
    l_g = sample_inductance(case, None if dev is None else dev.grid_inductance_pu_s)
    a, b, c, d = sample_block_matrices(case, l_g)
    n = case.converter.pade_order
    states = tuple(f"sample_{ax}{k + 1}" for ax in "dq" for k in range(n))
    return Block(a, b, c, d, states, _dq("v_s") + _dq(converter_output), _dq("v_s_sample"),
                 "delay")


def _outer_block(case: Case, op: OperatingPoint) -> Block | None:
    """The outer P and Q (or |v_s|) loops (``outer.enabled``, :mod:`dfiglab.devices.outer_loops`)."""
    if not case.outer.enabled:
        return None
    from dfiglab.devices.outer_loops import OUTER_STATE_GROUP, outer_block_matrices
    ref = case.drive_train.enabled             # the drive train's torque reference (eq. (D4))
    a, b, c, d, states = outer_block_matrices(case, op, with_reference=ref)
    return Block(a, b, c, d, states, _dq("v_s") + _dq("i_s") + (("t_ref",) if ref else ()),
                 _dq("i_ref"), OUTER_STATE_GROUP)


def _drive_train_block(case: Case, op: OperatingPoint) -> Block | None:
    """The two-mass drive train (``drive_train.enabled``, :mod:`dfiglab.devices.drive_train`)."""
    if not case.drive_train.enabled:
        return None
    from dfiglab.devices.drive_train import DRIVE_TRAIN_STATE_GROUP, drive_train_block_matrices
    a, b, c, d, states, inputs, outputs = drive_train_block_matrices(case, op)
    return Block(a, b, c, d, states, inputs, outputs, DRIVE_TRAIN_STATE_GROUP)


def _gsc_blocks(case: Case, op: OperatingPoint, gsc: GscDevice | None, with_grid: bool,
                branch: SeriesBranch | None) -> list[Block]:
    """The grid-side converter of the system (:mod:`dfiglab.modal.gsc_statespace`): the turbine
    plant (machine + filter + grid, replacing :func:`plant_block`) first, then the GSC's
    control blocks; [] without one."""
    if gsc is None:
        return []
    from dfiglab.modal import gsc_statespace as gs
    why = gs.state_space_refusal(case)
    if why is not None:
        raise ParameterError(why)
    r_s = case.machine.r_s_pu if case.model.include_stator_resistance else 0.0
    line = (branch.r_pu, branch.l_pu_s, branch.c_inv_pu_per_s) if with_grid else ()
    p = gs.gsc_linear_params(case, op, r_s, *line)
    raws = [gs.turbine_plant(p, with_grid)] + gs.gsc_control_blocks(
        p, case.converter.pade_order, case.gsc.pll == "own")
    return [Block(r.a[0], r.b[0], r.c[0], r.d[0], r.states, r.inputs, r.outputs, gs.GSC_GROUP,
                  r.groups) for r in raws]


def _check_representable(case: Case, grid: Grid | None, with_grid: bool,
                         device=None) -> tuple:
    """Refuse by name what has no state-space model: a device of the system without one,
    a grid element without a series branch, a sampled hold or PLL. Returns the system's
    device parts (of ``device`` when given: the case's device at a known operating point,
    e.g. a network turbine's, whose own grid need not carry it)."""
    sy = build_system(case, grid=grid) if device is None or with_grid else None
    parts = device_parts(sy.device if device is None else device)
    for d in parts:
        if "state space" not in device_methods(d):
            raise UnsupportedElementError(
                f"state space: device {device_name(d)!r} has no state-space model (the "
                "state-space model covers the stator path, its outer loops and the "
                "grid-side converter)")
    if with_grid:
        sy.grid.series_branch("state space")
    if case.converter.hold_model == "sampled":
        raise ParameterError("converter.hold_model: 'sampled' has no finite state-space "
                             "realisation (x/sinh x); use 'delay' here, or the discrete "
                             "model (dfiglab modes --discrete) for the sampled controller")
    if not pll_type(case.pll.discretization).state_space:
        raise ParameterError(f"pll.discretization: {case.pll.discretization!r} has no "
                             "continuous state-space model here; allowed: "
                             f"{', '.join(types_with('state_space'))} (the sampled PLL: the "
                             "discrete model, dfiglab modes --discrete)")
    return parts


def grid_text(case: Case, grid: Grid | None) -> str:
    """The grid of a linear model in words: the case's parameters, or the element's name."""
    if grid is not None:
        return grid.name
    return (f"SCR {case.grid.scr:g}, X/R {case.grid.x_over_r:g}, series compensation "
            f"{case.grid.series_compensation:g}")


def model_options(case: Case, with_grid: bool = True, grid: Grid | None = None) -> dict:
    """The model options a state-space result was computed with (for every summary).

    ``lossless_stator_flux``: R_s (as modelled) + R_g = 0 with the grid and no series
    capacitor, so the total stator flux has the undamped mode at dq +-j w1 that no control
    input reaches."""
    r_s = case.machine.r_s_pu if case.model.include_stator_resistance else 0.0
    branch = (grid_of(case) if grid is None else grid).series_branch("state space") \
        if with_grid else None
    r_g = branch.r_pu if with_grid else 0.0
    e = branch.c_inv_pu_per_s if with_grid else 0.0
    return {"model": "continuous state-space (analytical block assembly)",
            "f1_hz": case.machine.f1_hz,
            "lossless_stator_flux": bool(with_grid and r_s + r_g == 0.0 and e == 0.0),
            "delay": f"Pade order {case.converter.pade_order} of exp(-{case.converter.delay_samples:g} "
                     f"T_s s), T_s = {case.converter.sample_time_s:g} s",
            "include_stator_resistance": case.model.include_stator_resistance,
            "reshaping": case.reshaping.mode, "pll": "continuous (eq. 7)",
            "grid": grid_text(case, grid)}


def _assemble(case: Case, op: OperatingPoint | None, with_grid: bool,
              grid: Grid | None = None, device=None) -> LinearModel:
    parts = _check_representable(case, grid, with_grid, device)
    branch = None
    if with_grid:
        grid = grid_of(case) if grid is None else grid
        case = system_case(case, grid)          # R_s as the system keeps it (a capacitor)
        branch = grid.series_branch("state space")
    if op is None:
        op = operating_point(case, (grid_of(case) if grid is None else grid).equivalent_at_f1())
    mode = case.reshaping.mode
    delay = _delay_block(case)
    shaping = _reshaping_block(case, mode)
    outer = _outer_block(case, op)
    drive = _drive_train_block(case, op)
    v_r = "v_rc" if drive else "v_r"            # the drive train adds the slip EMF (eq. (D1))
    if delay and drive:
        delay = replace(delay, outputs=_dq(v_r))
    gsc = _gsc_blocks(case, op, next((d for d in parts if isinstance(d, GscDevice)), None),
                      with_grid, branch)
    blocks = [gsc[0] if gsc else plant_block(case, with_grid, grid=branch), _pll_block(case, op),
              _current_block(case, op, shaping is not None, "v_rot" if delay else v_r,
                             outer is not None or drive is not None)]
    sample = _sample_block(case, parts, v_r)
    blocks += [b for b in (delay, shaping, outer, drive, sample) if b is not None] + gsc[1:]
    external = _dq("v_g") if with_grid else _dq("v_s")
    outputs = _dq("i_s") + (_dq("v_s") if with_grid else ()) + _dq("i_r")
    outputs += (_dq("i_f") + _dq("i_pcc")) if gsc else ()
    a, b, c, d, states, groups = connect(blocks, external, outputs)
    return LinearModel(a, b, c, d, states, groups, external, outputs,
                       model_options(case, with_grid, grid), op)


def device_model(case: Case, op: OperatingPoint | None = None, device=None) -> LinearModel:
    """The DFIG + RSC + PLL seen from the PCC: input v_s, outputs (i_s, i_r) [p.u.].

    ``transfer_s`` of ``select(("i_s_d", "i_s_q"), ("v_s_d", "v_s_q"))`` is Y_dq of eq. (8)
    with the Pade delay.

    Parameters
    ----------
    case : Case
        The case (``reshaping.mode``, ``converter.pade_order``,
        ``model.include_stator_resistance`` as in the analytical model).
    op : OperatingPoint, optional
        Its operating point (computed when omitted).
    device : Device, optional
        The case's device at ``op`` (a network turbine's, :mod:`dfiglab.network.nodal`):
        its parts are checked instead of building the case's own system, whose grid need
        not carry the operating point.

    Returns
    -------
    LinearModel
        A (n, n), B (n, 2), C (4, n), D (4, 2); n = 8 + 2 pade_order + filter states
        (+ 2 pade_order with the decoupling: the sample of eq. (F2'), group "delay").
        With the grid-side converter also the outputs i_f and i_pcc = i_s + i_f (the
        turbine's admittance is the one from v_s to i_pcc; :mod:`dfiglab.modal.gsc_statespace`).

    Raises
    ------
    ParameterError
        For options without a finite realisation (sampled hold or PLL).
    NoOperatingPointError
        Beyond the nose of the P-V curve.
    """
    if device is not None and op is None:
        raise ValueError("device_model: a device needs its operating point (op)")
    return _assemble(case, op, with_grid=False, device=device)


def closed_loop_model(case: Case, op: OperatingPoint | None = None,
                      grid: Grid | None = None) -> LinearModel:
    """Device + Thevenin grid: input the grid source v_g, outputs (i_s, v_s, i_r) [p.u.].

    Its eigenvalues are the closed-loop poles (zeros of det(I + Y Z_g), dfiglab.stability.poles,
    with the same Pade delay), plus the stator-flux mode at +-j w1 when R_s = R_g = 0.

    Parameters
    ----------
    case : Case
        The case, as for :func:`device_model`.
    op : OperatingPoint, optional
        Its operating point (computed when omitted, behind the grid element).
    grid : Grid, optional
        The system's grid element (default the case's, :func:`dfiglab.devices.system.grid_of`);
        its :meth:`~dfiglab.grids.grid.Grid.series_branch` is the grid block, and an element
        without one is refused by name (:class:`dfiglab.grids.elements.UnsupportedElementError`).

    Returns
    -------
    LinearModel
        A (n, n), B (n, 2), C (6, n), D (6, 2) [p.u., time in s], same n as the device
        (with the grid-side converter C (10, n), D (10, 2): also i_f, i_pcc).
    """
    return _assemble(case, op, with_grid=True, grid=grid)
