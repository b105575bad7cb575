"""What a member settles on, from its late-motion features: the attractor's kind and axis.

Inputs (from :class:`~delaymap.result.EnsembleResult`): the time mean and the componentwise
range of M over the last window, the two Poincare sections (upward zero crossings of M2 and of
M3 with the state there) and, when integrated, the two largest Lyapunov exponents. Used by
:func:`delaymap.classify.classify` for members that left the linear regime about +e1.

Names (``fate``; ``{axis}`` is one of +e1, -e1, +e2, -e2, +e3, -e3, the principal axis nearest
the last window's mean of M):

- ``equilibrium {axis}``: the last window is at rest (every component's range below
  ``rest_tol`` |M|), or the exponents say it is still approaching it (lambda1 < 0);
- ``limit cycle about {axis} (symmetric|asymmetric)``: the kept section points repeat after
  one crossing; the orbit stays in the hemisphere of that axis; symmetric when the transverse
  components' ranges are centred on 0 (the orbit is its own image under the body's half-turn
  about that axis), asymmetric otherwise;
- ``limit cycle crossing the equator``: periodic, but no hemisphere holds the orbit;
- ``period-k cycle about {axis}`` (or ``crossing the equator``): the section points repeat
  after k > 1 crossings (k distinct points), k <= C / 3;
- ``chaotic``: lambda1 > 0 beyond its spread; ``quasi-periodic``: lambda1 = lambda2 = 0 within
  their spreads and the section points do not repeat; ``aperiodic``: no repetition and no
  exponents measured to tell the two apart;
- ``not settled`` (named by the classifier): still moving away at T, settled on nothing yet.
"""

from __future__ import annotations

import warnings

import numpy as np

AXES = ("+e1", "-e1", "+e2", "-e2", "+e3", "-e3")


def nearest_axis(mean: np.ndarray) -> np.ndarray:
    """The principal axis nearest each mean vector (n, 3): names from :data:`AXES`."""
    k = np.argmax(np.abs(mean), axis=1)
    sign = np.where(mean[np.arange(len(mean)), k] >= 0, "+", "-")
    return np.array([f"{s}e{j + 1}" for s, j in zip(sign, k, strict=True)], dtype=object)


def section_period(times: np.ndarray, points: np.ndarray, count: np.ndarray, T: float,
                   scale: np.ndarray, tol: float, t_start: float = 0.0):
    """Repetition of the kept section points: (k, period), k = 0 where they do not repeat.

    times (n, C) oldest first, points (n, C, 2), count (n,); only crossings in the second half
    of the features' span [t_start, T] count (t_start = 0 unless continued). k is the smallest
    k <= C / 3 such that at least 3 k of them are kept and the points j, j + k, j + 2 k, ...
    coincide within tol * scale for every j (so a slow drift, as on a spiral towards an
    equilibrium, does not pass); period = k times the mean crossing
    interval there [time].
    """
    n, c = times.shape
    late = np.nan_to_num(times, nan=-np.inf) > t_start + (T - t_start) / 2
    n_late = late.sum(axis=1)
    pts = np.where(late[:, :, None], points, np.nan)
    k_found = np.zeros(n, dtype=np.int64)
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN classes
        for k in range(1, c // 3 + 1):
            spread = np.zeros(n)
            for r in range(k):
                cls = pts[:, r::k, :]
                spread = np.maximum(spread, np.nanmax(np.nanmax(cls, axis=1)
                                                      - np.nanmin(cls, axis=1), axis=1))
            ok = (n_late >= 3 * k) & (k_found == 0) & (spread < tol * scale)
            k_found[ok] = k
        first = np.where(late, times, np.inf).min(axis=1)
        last = np.where(late, times, -np.inf).max(axis=1)
        gap = (last - first) / np.maximum(n_late - 1, 1)
        return k_found, np.where(k_found > 0, k_found * gap, np.nan)


def attractor_fates(result, cfg) -> dict[str, np.ndarray]:
    """Per member: ``at_rest`` (bool), ``axis`` (names), ``cycle_k`` (section repetition, 0:
    none), ``cycle_period`` [time], ``cycle_name`` (fate for periodic members), ``rest_name``
    (fate for members at rest), ``chaotic``, ``quasi_periodic``, ``approaching`` (bools),
    ``amplitude`` [rad]: the largest angle between M and that axis over the last window."""
    m = result.members.m
    if result.last_window_mean is None:  # features without the attractor's (a hand-made result)
        return _unknown(len(m))
    mean, lo, hi = result.last_window_mean, result.last_window_min, result.last_window_max
    span = hi - lo
    with np.errstate(invalid="ignore"):
        at_rest = (span < cfg.rest_tol * m[:, None]).all(axis=1)
    axis = nearest_axis(np.nan_to_num(mean))
    k2, p2 = section_period(result.crossings, result.section_m2, result.crossing_count,
                            result.T, m, cfg.section_tol, result.t_start)
    k3, p3 = section_period(result.crossings_m3, result.section_m3, result.crossing_count_m3,
                            result.T, m, cfg.section_tol, result.t_start)
    cycle_k = np.where(k2 > 0, k2, k3)
    cycle_period = np.where(k2 > 0, p2, p3)
    idx = np.array([int(a[2]) - 1 for a in axis])
    rows = np.arange(len(m))
    sign = np.array([1.0 if a[0] == "+" else -1.0 for a in axis])
    along_lo, along_hi = lo[rows, idx] * sign, hi[rows, idx] * sign
    with np.errstate(invalid="ignore"):
        amplitude = np.arccos(np.clip(np.minimum(along_lo, along_hi) / m, -1.0, 1.0))
    in_hemisphere = np.minimum(along_lo, along_hi) > 0
    trans = np.ones((len(m), 3), dtype=bool)
    trans[rows, idx] = False
    centre = np.abs(hi + lo)
    with np.errstate(invalid="ignore"):
        sym = ((centre <= cfg.symmetry_tol * np.maximum(span, 1e-300 * m[:, None]))
               | ~trans).all(axis=1)
    names = []
    for i in range(len(m)):
        where = f"about {axis[i]}" if in_hemisphere[i] else "crossing the equator"
        if cycle_k[i] <= 1:
            kind = "limit cycle " + where
            if in_hemisphere[i]:
                kind += " (symmetric)" if sym[i] else " (asymmetric)"
        else:
            kind = f"period-{cycle_k[i]} cycle {where}"
        names.append(kind)
    chaotic = quasi = approaching = np.zeros(len(m), dtype=bool)
    if result.lyapunov is not None:
        lam1, spread1 = result.lyapunov[:, 0], result.lyapunov_spread[:, 0]
        margin = np.maximum(3 * spread1, cfg.lyapunov_tol)
        chaotic = lam1 > margin
        quasi = np.abs(lam1) <= margin
        approaching = lam1 < -margin
    return {
        "at_rest": at_rest, "axis": axis, "cycle_k": cycle_k, "cycle_period": cycle_period,
        "cycle_name": np.array(names, dtype=object), "amplitude": amplitude,
        "rest_name": np.array([f"equilibrium {a}" for a in axis], dtype=object),
        "chaotic": chaotic, "quasi_periodic": quasi, "approaching": approaching,
    }


def _unknown(n: int) -> dict[str, np.ndarray]:
    """:func:`attractor_fates` for members whose attractor features are absent."""
    no = np.zeros(n, dtype=bool)
    return {
        "at_rest": no, "axis": np.full(n, "+e1", dtype=object), "cycle_k": np.zeros(n, int),
        "amplitude": np.full(n, np.nan),
        "cycle_period": np.full(n, np.nan), "cycle_name": np.full(n, "limit cycle", dtype=object),
        "rest_name": np.full(n, "equilibrium", dtype=object), "chaotic": no,
        "quasi_periodic": no, "approaching": no,
    }
