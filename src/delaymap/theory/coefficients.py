"""Coefficients of the characteristic equation (6.10) and the paper's thresholds (6.11)-(6.15).

On the tangent plane of the sphere at M1 = (m, 0, 0) the characteristic equation is

    lambda^2 + a lambda exp(-lambda tau) + b exp(-2 lambda tau) + c = 0,

with, from the linearisation (6.7)-(6.8) (see ``_model.tangent_matrices``),

    a = alpha m^2 [I3 (I1 - I2) + I2 (I1 - I3)] / (I1 I2 I3),
    b = alpha^2 m^4 (I1 - I2)(I1 - I3) / (I1^2 I2 I3),
    c = m^2 (I1 - I2)(I1 - I3) / (I1^2 I2 I3)            (so b = alpha^2 m^2 c).

(6.9)/(6.10) as printed agree with this; (6.13) prints I1^2 I2 I3 in the denominator of a,
i.e. a_paper = a / I1. b and c of (6.13) are right.

At the other steady rotations m e_k (``axis=k``) the characteristic equation has the same form
with the moments permuted cyclically, (I1, I2, I3) -> (I_k, I_i, I_j), (k, i, j) in cyclic order
(see ``_model``); a, b, c are symmetric in (I_i, I_j), so the orientation of the permutation
does not show in them:

    a_k = alpha m^2 [I_j (I_k - I_i) + I_i (I_k - I_j)] / (I_k I_i I_j),
    b_k = alpha^2 m^2 c_k,   c_k = m^2 (I_k - I_i)(I_k - I_j) / (I_k^2 I_i I_j).

Signs: c_k > 0 on the major and on the minor axis, c_k < 0 on the intermediate one; a_k has
the sign of alpha on the major axis and the opposite sign on the minor axis.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from ._model import axis_inertia, check_params


def characteristic_coefficients(alpha, m, I1, I2, I3, *, axis: int = 1):
    """(a, b, c) of (6.10) derived from (6.7)-(6.8) at m e_axis; arrays of the broadcast shape.

    Units: a [1/time], b and c [1/time^2]; alpha [1/angular momentum], m [angular momentum],
    I [moment of inertia]. They depend on m through m^2 only. ``axis`` 1, 2 or 3: the
    rotation about e_axis (the moments are permuted cyclically, see the module docstring).
    """
    alpha, m, I1, I2, I3 = check_params(alpha, m, I1, I2, I3)
    I1, I2, I3 = axis_inertia(I1, I2, I3, axis)
    k = I3 * (I1 - I2) + I2 * (I1 - I3)
    a = alpha * m**2 * k / (I1 * I2 * I3)
    c = m**2 * (I1 - I2) * (I1 - I3) / (I1**2 * I2 * I3)
    b = alpha**2 * m**2 * c
    return a, b, c


def paper_coefficients(alpha, m, I1, I2, I3):
    """(a, b, c) exactly as printed in (6.13) (a has I1^2 I2 I3 in its denominator)."""
    alpha, m, I1, I2, I3 = check_params(alpha, m, I1, I2, I3)
    k = I3 * (I1 - I2) + I2 * (I1 - I3)
    a = alpha * m**2 * k / (I1**2 * I2 * I3)
    b = alpha**2 * m**4 * (I1 - I2) * (I1 - I3) / (I1**2 * I2 * I3)
    c = m**2 * (I1 - I2) * (I1 - I3) / (I1**2 * I2 * I3)
    return a, b, c


def tau_c_paper(alpha, m, I1, I2, I3):
    """tau_c of (6.11) as printed [time]; inf where alpha = 0 or I1 equals I2 or I3."""
    alpha, m, I1, I2, I3 = check_params(alpha, m, I1, I2, I3)
    num = I1 * (I3 * (I1 - I2) + I2 * (I1 - I3))
    den = 3 * np.abs(alpha) * m**2 * (I1 - I2) * (I1 - I3)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(den != 0, num / np.where(den != 0, den, 1.0), np.inf)


def _paper_omega_tau(a, b, c, case_14):
    """omega_0, tau_0 of (6.14) (case_14 True) or (6.15); nan where omega_0 is not real > 0."""
    disc = a * a - 4 * (b - c)
    root = np.sqrt(np.where(disc >= 0, disc, np.nan))
    omega = np.where(case_14, (a + root) / 2, (-a + root) / 2)
    phase = np.where(case_14, np.pi / 2, 3 * np.pi / 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        tau = np.where(omega > 0, phase / np.where(omega > 0, omega, 1.0), np.nan)
    return omega, tau


def paper_thresholds(alpha, m, I1, I2, I3) -> pd.DataFrame:
    """The paper's thresholds as it states them, one row per broadcast input element.

    Columns: tau_c_paper (6.11); paper_case "6.14" where |m| < 1/|alpha| else "6.15";
    omega0_paper, tau0_paper from that case with the printed a, b, c of (6.13);
    omega0_formula, tau0_formula from the same case formula with the derived a (b, c agree).
    tau0 is nan where the formula gives no positive real omega0 (e.g. (6.15) when
    a^2 - 4 (b - c) < a^2, which is the case for every |m| > 1/|alpha| with I1 largest).
    """
    alpha, m, I1, I2, I3 = check_params(alpha, m, I1, I2, I3)
    ap, bp, cp = paper_coefficients(alpha, m, I1, I2, I3)
    a, b, c = characteristic_coefficients(alpha, m, I1, I2, I3)
    case_14 = np.abs(alpha * m) < 1
    w_p, t_p = _paper_omega_tau(ap, bp, cp, case_14)
    w_f, t_f = _paper_omega_tau(a, b, c, case_14)
    return pd.DataFrame(
        {
            "tau_c_paper": tau_c_paper(alpha, m, I1, I2, I3).reshape(-1),
            "omega0_paper": w_p.reshape(-1),
            "tau0_paper": t_p.reshape(-1),
            "omega0_formula": w_f.reshape(-1),
            "tau0_formula": t_f.reshape(-1),
            "paper_case": np.where(case_14, "6.14", "6.15").reshape(-1),
        }
    )
