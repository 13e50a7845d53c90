"""The built-in complete turbines (outer loops and drive train on; docs/cases.md)."""

from __future__ import annotations

import numpy as np
import pytest

from dfiglab import with_overrides
from dfiglab.drive_train import DriveTrainDFIGDevice
from dfiglab.params import BUILTIN_CASES, load_case
from dfiglab.params.builtin import GE_1P5MW_CASE, GENERIC_2MW_CASE, GENERIC_2MW_COMPLETE_CASE
from dfiglab.statespace import closed_loop_model
from dfiglab.system import build_system

COMPLETE = ("paper_complete", "generic_2mw_complete", "ge_1p5mw")


@pytest.mark.parametrize("name", COMPLETE)
def test_complete_cases_have_every_element_and_write_a_commented_file(name, tmp_path):
    from dfiglab.cli import main
    c = BUILTIN_CASES[name]
    assert c.outer.enabled and c.drive_train.enabled and c.model.include_stator_resistance
    assert isinstance(build_system(c).device, DriveTrainDFIGDevice)
    out = tmp_path / f"{name}.toml"
    assert main(["case", "init", str(out), "--case", name]) == 0
    text = out.read_text()
    assert "[drive_train]" in text and "two-mass" in text and "[outer]" in text
    assert load_case(str(out)) == c


def test_generic_2mw_complete_is_the_2mw_machine():
    assert GENERIC_2MW_COMPLETE_CASE.machine == GENERIC_2MW_CASE.machine
    assert GENERIC_2MW_COMPLETE_CASE.current_control == GENERIC_2MW_CASE.current_control


def test_ge_1p5mw_base_and_torsional_mode_on_a_60_hz_base():
    """575 V, 1.667 MVA, 60 Hz: V_b = 575 sqrt(2/3) = 469.5 V peak; the two-mass mode at
    sqrt(K w_b (H_t + H_g) / (2 H_t H_g)) / (2 pi) with w_b = 2 pi 60 (2.99 Hz for the
    MathWorks shaft data), found in the closed-loop eigenvalues on a stiff grid within 2 %:
    the formula holds the electrical torque fixed; this machine's current loop (K_p = 0.3,
    bandwidth K_p / (sigma L_r) ~ 55 Hz, a tenth of the paper's) makes the torque follow
    the speed through the slip EMF with a lag at 3 Hz, a small electrical spring (the
    paper machine's loop holds 1 %, tests/test_turbine_drive_train.py)."""
    c = GE_1P5MW_CASE
    assert abs(c.bases.voltage_v - 575.0 * np.sqrt(2.0 / 3.0)) < 1e-9
    assert abs(c.bases.omega_rad_s - 2 * np.pi * 60.0) < 1e-12
    d = c.drive_train
    f = np.sqrt(d.k_shaft_pu * 2 * np.pi * 60.0 * (d.h_turbine_s + d.h_generator_s)
                / (2 * d.h_turbine_s * d.h_generator_s)) / (2 * np.pi)
    sy = build_system(with_overrides(c, {"grid.scr": 50.0, "converter.delay_model": "pade"}))
    lm = closed_loop_model(sy.case, sy.operating_point, sy.grid)
    w, v = np.linalg.eig(lm.a)
    dt = np.array([g == "drive_train" for g in lm.groups])
    part = np.abs(v[dt]).sum(axis=0) / np.abs(v).sum(axis=0)
    lam = w[np.argmax(np.where(w.imag > 0, part, -1.0))]
    assert abs(lam.imag / (2 * np.pi) - f) < 0.02 * f
