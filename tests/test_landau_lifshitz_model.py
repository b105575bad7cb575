"""The Landau-Lifshitz model (2.4) in the seam: rhs, tangent, singular observable, parameters."""

from __future__ import annotations

import ast
import inspect
import math

import numpy as np
import pandas as pd
import pytest

from delaymap.errors import DelaymapInputError
from delaymap.method_of_steps import solve_model
from delaymap.models import MODELS, RIGID_BODY, base
from delaymap.models.landau_lifshitz import model as llm
from delaymap.models.landau_lifshitz.model import LANDAU_LIFSHITZ as LL

RNG = np.random.default_rng(1234)


def _random(n=50, spread=0.6):
    """Random states, delayed states with M . M~ > 0, and parameters (gamma, lambda, B)."""
    y = RNG.normal(size=(n, 3))
    yd = y * RNG.uniform(0.5, 1.5, size=(n, 1)) + spread * RNG.normal(size=(n, 3))
    flip = np.sum(y * yd, -1) < 0
    yd[flip] *= -1
    p = np.column_stack([RNG.normal(size=n), RNG.normal(size=n), RNG.normal(size=(n, 3))])
    return y, yd, p


def _direct(y, yd, p):
    """(2.4) written independently: the angle theta by arccos, then the printed formula."""
    gamma, lam, B = p[:, 0:1], p[:, 1:2], p[:, 2:5]
    nm, nd = np.linalg.norm(y, axis=-1), np.linalg.norm(yd, axis=-1)
    theta = np.arccos(np.clip(np.sum(y * yd, -1) / (nm * nd), -1, 1))
    coef = lam[:, 0] / (nm**2 * np.cos(theta))
    return gamma * np.cross(y, B) + coef[:, None] * np.cross(y, np.cross(yd, B))


def test_registered_and_rigid_body_unchanged():
    assert MODELS["landau_lifshitz"] is LL
    assert MODELS["rigid_body"] is RIGID_BODY
    assert RIGID_BODY.singular is None
    assert LL.params == ("gamma", "lambda", "B1", "B2", "B3")
    assert LL.n_prepared == len(LL.prepare((1.0, 2.0, 3.0), (0.1, 0.2, 0.3, 0.4, 0.5)))


def test_rhs_is_eq_2_4():
    y, yd, p = _random()
    np.testing.assert_allclose(LL.rhs(y, yd, p), _direct(y, yd, p), rtol=1e-6, atol=1e-12)


def test_rhs_does_not_assume_equal_norms():
    """Scaling M~ by a factor leaves (2.4) unchanged except through M~ x B: cos theta, hence
    the coefficient, is scale-free, and the model must reproduce that exactly."""
    y, yd, p = _random()
    f1 = LL.rhs(y, yd, p)
    f2 = LL.rhs(y, 3.0 * yd, p)
    g = p[:, 0:1] * np.cross(y, p[:, 2:5])
    np.testing.assert_allclose(f2 - g, 3.0 * (f1 - g), rtol=1e-12, atol=1e-12)


def test_norm_conserved_identically():
    """M . f(M, M~) = 0 for any M, M~ (both terms are M x something): d|M|^2/dt = 0 (2.6)."""
    y, yd, p = _random(200)
    f = LL.rhs(y, yd, p)
    scale = np.linalg.norm(y, axis=-1) * np.linalg.norm(f, axis=-1)
    assert np.all(np.abs(np.sum(y * f, -1)) <= 1e-14 * scale)


def test_tangent_matches_finite_differences():
    y, yd, p = _random(40)
    J0, J1 = LL.jacobians(y, yd, p)
    h = 1e-6
    for j in range(3):
        e = np.zeros(3)
        e[j] = h
        d0 = (LL.rhs(y + e, yd, p) - LL.rhs(y - e, yd, p)) / (2 * h)
        d1 = (LL.rhs(y, yd + e, p) - LL.rhs(y, yd - e, p)) / (2 * h)
        np.testing.assert_allclose(J0[..., j], d0, rtol=1e-6, atol=1e-7)
        np.testing.assert_allclose(J1[..., j], d1, rtol=1e-6, atol=1e-7)


def test_equilibria_are_fixed_points():
    B = np.array([0.3, -1.1, 0.4])
    p = np.array([0.7, 0.9, *B])
    for name, M in llm.equilibria(2.0, B).items():
        np.testing.assert_allclose(LL.rhs(M, M, p), 0.0, atol=1e-14, err_msg=name)
    # a point off the axis is not (the two terms are orthogonal and nonzero)
    M = llm.initial_state(2.0, B, 0.3, 0.0)
    assert np.linalg.norm(LL.rhs(M, M, p)) > 0.1


def test_singular_is_cos_theta_and_flags_perpendicular():
    y, yd, p = _random()
    d = LL.prepare(tuple(yd.T), tuple(p.T))
    cos = np.sum(y * yd, -1) / (np.linalg.norm(y, axis=-1) * np.linalg.norm(yd, axis=-1))
    np.testing.assert_allclose(LL.singular(tuple(y.T), d, tuple(p.T)), cos, rtol=1e-13)
    # M~ perpendicular to M: the observable is 0 and the coefficient is infinite;
    # beyond 90 degrees it is negative (the damping has flipped sign).
    pp = tuple(np.array([1.0, 0.5, 0.0, 0.0, 1.0]))
    M = (np.array(1.0), np.array(0.0), np.array(0.0))
    for angle, sign in ((0.5 * math.pi, 0), (0.6 * math.pi, -1), (0.4 * math.pi, 1)):
        Md = (np.array(math.cos(angle)), np.array(math.sin(angle)), np.array(0.0))
        val = float(LL.singular(M, LL.prepare(Md, pp), pp))
        assert np.sign(np.round(val, 12)) == sign
    Md = (np.array(0.0), np.array(1.0), np.array(0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        c = llm.coefficient(M, LL.prepare(Md, pp))
    assert not np.isfinite(c)


def _float_constants(fn):
    tree = ast.parse(inspect.getsource(fn).lstrip())
    bad = [n for n in ast.walk(tree) if isinstance(n, ast.Constant) and isinstance(n.value, float)]
    branches = [n for n in ast.walk(tree) if isinstance(n, (ast.If, ast.IfExp))]
    return bad, branches


@pytest.mark.parametrize("name", ["prepare", "rate", "tangent", "singular", "coefficient",
                                  "cross", "dot"])
def test_component_functions_kernel_safe(name):
    """No Python float literals and no branches (Taichi's lane vectors reject both)."""
    bad, branches = _float_constants(getattr(llm, name))
    assert not bad and not branches


def test_sqrt_hook_dispatch():
    class Expr:
        def __init__(self, v):
            self.v = v

    saved = base._KERNEL_SQRT[0]
    try:
        base.bind_sqrt(None)
        with pytest.raises(TypeError):
            base.sqrt(Expr(4.0))
        base.bind_sqrt(lambda e: Expr(math.sqrt(e.v)))
        assert base.sqrt(Expr(9.0)).v == 3.0
        assert base.sqrt(np.array([4.0, 16.0])).tolist() == [2.0, 4.0]
        assert base.sqrt(2.25) == 1.5
    finally:
        base.bind_sqrt(saved)


def test_kernel_params_tables():
    df = pd.DataFrame({"gamma": [1.0, 2.0], "lambda": [0.1, -0.2], "B": [0.5, 2.0],
                       "branch": [1.0, -1.0]})
    p = LL.kernel_params(df)
    np.testing.assert_array_equal(p, [[1.0, 0.1, 0.5, 0, 0], [2.0, -0.2, -2.0, 0, 0]])
    p = LL.kernel_params({"gamma": [1.0], "lam": [0.3], "B1": [0.1], "B2": [0.2], "B3": [0.3]})
    np.testing.assert_array_equal(p, [[1.0, 0.3, 0.1, 0.2, 0.3]])
    assert p.dtype == np.float64 and p.shape == (1, len(LL.params))
    with pytest.raises(DelaymapInputError):
        LL.kernel_params({"gamma": [1.0], "lambda": [0.3]})
    with pytest.raises(DelaymapInputError):
        LL.kernel_params({"gamma": [1.0], "lambda": [0.3], "B": [1.0], "branch": [0.5]})


def test_initial_state_about_e1_for_both_branches():
    """With B = branch |B| e1 the studied equilibrium is m e1 and the history is the rigid
    body's m (cos eps, sin eps cos psi, sin eps sin psi) for either branch."""
    for branch in (1.0, -1.0):
        M0 = llm.initial_state(2.0, [branch * 0.7, 0, 0], 0.1, 0.4, branch)
        expect = 2.0 * np.array([math.cos(0.1), math.sin(0.1) * math.cos(0.4),
                                 math.sin(0.1) * math.sin(0.4)])
        np.testing.assert_allclose(M0, expect, atol=1e-15)
    b, u, v = llm.unit_frame([0.2, -0.4, 1.0])
    np.testing.assert_allclose(np.cross(u, v), b, atol=1e-15)


def test_norm_conserved_along_simulation():
    """|M(t)| stays |M(0)| along a large-amplitude delayed trajectory (independent integrator),
    while M itself moves by O(1)."""
    p = np.array([1.0, 0.8, 0.0, 0.0, 1.3])
    M0 = llm.initial_state(1.5, p[2:], 0.6, 0.2, branch=-1.0)
    t, M = solve_model(LL, p, M0, tau=0.3, T=20.0)
    norms = np.linalg.norm(M, axis=1)
    assert np.max(np.abs(norms - 1.5)) < 1e-8
    assert np.max(np.linalg.norm(M - M0, axis=1)) > 0.5
