"""An independent long-run integrator of (6.6) with its own tangent code, for checks only.

Shares nothing with the kernels or :mod:`delaymap.models`: the right-hand side and its two
Jacobian matrices are written out again in the loop (J0 = df/dM, J1 = df/dM~ as 3 x 3 matrices,
not the seam's component-form tangent map), and the loop is compiled by numba (``pip install
numba``; the ``test`` extra has it). Used by the tests and by ``benchmarks/fates_check.py`` to
judge the survey's fates, periods and Lyapunov exponents at longer horizons and smaller steps
than the survey uses.

The scheme (RK4 on delay-aligned steps, Hermite midpoints, the tangent pair and its
renormalisation) is compiled in :mod:`delaymap.independent_kernel`; this module runs it
(:func:`long_run`) and judges the fate of a run apart from the classifier
(:func:`reference_fate`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .independent_kernel import build_kernel


@dataclass(frozen=True)
class LongRun:
    """One member integrated by :func:`long_run`.

    t, M: samples every ``stride`` steps, shapes (S,), (S, 3); status: "ok" or "non-finite".
    sec2, sec3: upward zero crossings of M2 and of M3: rows (t, M1, M3) and (t, M1, M2).
    renorm_t, renorm_log: times of the renormalisations and the cumulative log growth of the two
    orthonormalised tangent vectors there, shapes (R,), (R, 2) (empty without ``lyapunov``).
    h: the step used [time].
    """

    t: np.ndarray
    M: np.ndarray
    sec2: np.ndarray
    sec3: np.ndarray
    renorm_t: np.ndarray
    renorm_log: np.ndarray
    h: float
    status: str

    def exponents(self, t_from: float) -> tuple[np.ndarray, np.ndarray]:
        """(lambda1, lambda2) [1/time]: least-squares slopes of the cumulative log growth over
        renormalisations at t >= t_from, and their spreads (standard deviation of the slopes of
        four equal sub-spans over 2)."""
        use = self.renorm_t >= t_from
        t, L = self.renorm_t[use], self.renorm_log[use]
        if t.size < 8:
            return np.full(2, np.nan), np.full(2, np.nan)
        lam = np.polyfit(t, L, 1)[0]
        parts = np.array_split(np.arange(t.size), 4)
        sub = np.array([np.polyfit(t[p], L[p], 1)[0] for p in parts])
        return lam, sub.std(axis=0, ddof=1) / 2.0


_RUN = []


def long_run(*, tau: float, alpha: float, m: float, inertia=(0.8, 0.5, 0.4), eps: float = 0.05,
             psi: float = 0.0, T: float, h: float = 0.01, stride: int = 10,
             lyapunov: bool = True, renorm_time: float = 1.0) -> LongRun:
    """Integrate one member of (6.6) from the constant history M(s) = m (cos eps, sin eps cos
    psi, sin eps sin psi) to T [time] with steps h_i = tau / ceil(tau / h) (h for tau = 0);
    samples every ``stride`` steps; tangent pair renormalised about every ``renorm_time``."""
    if not _RUN:
        _RUN.append(build_kernel())
    N = int(np.ceil(tau / h - 1e-9)) if tau > 0 else 0
    hi = tau / N if N else h
    n_steps = int(round(T / hi))
    invI = 1.0 / np.asarray(inertia, dtype=float)
    M0 = m * np.array([np.cos(eps), np.sin(eps) * np.cos(psi), np.sin(eps) * np.sin(psi)])
    e = np.zeros(3)
    e[int(np.argmin(np.abs(M0)))] = 1.0
    u1 = np.cross(M0, e)
    u1 /= np.linalg.norm(u1)
    u2 = np.cross(M0, u1) / np.linalg.norm(M0)
    renorm = max(1, int(round(renorm_time / hi)))
    t, M, s2, s3, rt, rl, st = _RUN[0](float(tau), float(alpha), tuple(invI), tuple(M0),
                                       n_steps, hi, N, int(stride), bool(lyapunov), renorm,
                                       tuple(u1), tuple(u2))
    return LongRun(t=t, M=M, sec2=s2, sec3=s3, renorm_t=rt, renorm_log=rl, h=hi,
                   status="ok" if st == 0 else "non-finite")


# Half-turns about the principal axes: the body's symmetries (R_k fixes e_k).
HALF_TURNS = (np.diag([1.0, -1.0, -1.0]), np.diag([-1.0, 1.0, -1.0]), np.diag([-1.0, -1.0, 1.0]))


def orbit_distance(M: np.ndarray, t: np.ndarray, period: float, R: np.ndarray) -> float:
    """Largest distance from the image under R of 64 points of the last period of the sampled
    orbit (M at times t, shapes (S, 3), (S,)) to the orbit itself (the polyline through its
    samples over that period): 0 where R maps the orbit onto itself as a set."""
    last = t >= t[-1] - period * (1 + 1e-9) - (t[1] - t[0])
    P = M[last]
    image = P[np.linspace(0, len(P) - 1, 64).astype(int)] @ R.T
    a, b = P[:-1], P[1:]
    ab = b - a
    w = np.clip(np.einsum("ijk,jk->ij", image[:, None, :] - a[None], ab)
                / np.maximum(np.einsum("jk,jk->j", ab, ab), 1e-300), 0.0, 1.0)
    nearest = a[None] + w[:, :, None] * ab[None]
    return float(np.sqrt(((image[:, None, :] - nearest) ** 2).sum(axis=2)).min(axis=1).max())


def reference_fate(run: LongRun, m: float, tail: float = 0.4) -> dict:
    """What the member of ``run`` settles on, judged from its last ``tail`` share only, by rules
    written apart from :mod:`delaymap.classify` (for checks): a dict with ``cls`` (converging,
    periodic, divergent), ``name`` (the survey's fate vocabulary), ``axis``, ``period`` [time],
    ``k`` (section returns per period), ``lam`` and ``spread`` (the exponents there).

    Rest: every component ranges less than 1e-6 m. Periodic: the points of one Poincare
    section (M2 = 0 or M3 = 0, upward) return within 1e-6 m after k crossings (k <= 200, the
    smallest; the period is the mean return time); the orbit is about the principal axis
    nearest its mean unless it leaves that axis's hemisphere (and is not symmetric with its
    mean 0.1 m or more along that axis), and
    symmetric when the half-turn about that axis maps the orbit onto itself as a set (k = 1;
    :func:`orbit_distance`, to 1e-3 m: sample the run densely, ``stride`` 1 or 2). Else
    the exponents: chaotic with lambda1 > max(3 spreads, 1e-3), quasi-periodic with both
    within that of 0, an equilibrium still approached with lambda1 below minus that, else
    unresolved.
    """
    if run.status != "ok":
        return dict(cls="divergent", name="non-finite", axis=None, period=np.nan, k=0,
                    lam=np.full(2, np.nan), spread=np.full(2, np.nan))
    T = run.t[-1]
    t0 = T * (1 - tail)
    sel = run.t >= t0
    M, t = run.M[sel], run.t[sel]
    mean = M.mean(axis=0)
    j = int(np.argmax(np.abs(mean)))
    sign = 1.0 if mean[j] >= 0 else -1.0
    axis = f"{'+' if sign > 0 else '-'}e{j + 1}"
    along = sign * M[:, j] / m
    lam, spread = run.exponents(t0) if run.renorm_t.size else (np.full(2, np.nan),) * 2
    out = dict(axis=axis, lam=lam, spread=spread, period=np.nan, k=0)
    if (M.max(axis=0) - M.min(axis=0)).max() < 1e-6 * m:
        cls = "converging" if axis == "+e1" else "divergent"
        return {**out, "cls": cls, "name": f"equilibrium {axis}"}
    found = None
    for sec in (run.sec2, run.sec3):
        s = sec[sec[:, 0] >= t0]
        for k in range(1, min(200, len(s) // 2) + 1):
            if np.abs(s[k:, 1:] - s[:-k, 1:]).max() < 1e-6 * m:
                period = float((s[k:, 0] - s[:-k, 0]).mean())
                if found is None or k < found[0]:
                    found = (k, period)
                break
    if found is not None:
        k, period = found
        in_hemisphere = along.min() > 0
        symmetric = False
        if k == 1:
            symmetric = orbit_distance(M, t, period, HALF_TURNS[j]) < 1e-3 * m
        if in_hemisphere or (symmetric and abs(mean[j]) >= 0.1 * m):
            where = f"about {axis}"
        else:
            where = "crossing the equator"
        if k == 1:
            name = f"limit cycle {where}"
            if where != "crossing the equator":
                name += " (symmetric)" if symmetric else " (asymmetric)"
        else:
            name = f"period-{k} cycle {where}"
        return {**out, "cls": "periodic", "name": name, "period": period, "k": k,
                "axis": None if where == "crossing the equator" else axis}
    margin = np.maximum(3 * spread, 1e-3)
    if lam[0] < -margin[0]:  # still approaching an equilibrium (a slow decay)
        cls = "converging" if axis == "+e1" else "divergent"
        return {**out, "cls": cls, "name": f"equilibrium {axis}"}
    if lam[0] > margin[0]:
        name = "chaotic"
    elif (np.abs(lam) <= margin).all():
        name = "quasi-periodic"
    else:
        name = "unresolved"
    return {**out, "cls": "divergent", "name": name, "axis": None}
