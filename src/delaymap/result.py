"""The result of an ensemble integration and the decoding of the kernels' raw features.

:class:`EnsembleResult` holds the streaming features per member (NumPy arrays, one row per
member); :func:`build_result` turns a layout's :class:`~delaymap.layouts.RawFeatures` into it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from .grid_point import GridPoint
from .layouts import LaunchInputs, RawFeatures
from .members import Members
from .models.rigid_body import energy
from .plan import StepPlan
from .status import Status, status_labels


@dataclass
class EnsembleResult:
    """Streaming features of an integrated ensemble.

    Attributes:
        members: the member parameters.
        T: final time; every member's state is at exactly t = T.
        t_start: start [time] of the span [t_start, T] the features cover: 0, or for members
            continued to a longer horizon (:func:`delaymap.integrate.continue_ensemble`) the
            horizon they were continued from. Crossing times are absolute times either way.
        final_state: y(T), shape (n, dim) (M(T), dim 3, for the sphere models).
        window_angle: max deviation angle [rad] (the geometry's deviation: from e1 for the
            sphere models) in each of K equal windows of
            [t_start, T], shape (n, K).
        initial_angle: deviation angle at t = 0 [rad] (= |eps| folded to [0, pi]), shape (n,);
            continued: at the first node of the span (the last grid node before t_start).
        last_window_max_abs: max |M2| and |M3| over the last window, shape (n, 2).
        crossings: times of the last C upward zero crossings of M2, oldest first, NaN-padded,
            shape (n, C); crossing_count: how many there were in all, shape (n,).
        norm_drift: max_t | |M(t)| / m - 1 |, shape (n,): an invariant check (|M| is conserved
            by (6.6)), not an estimate of the error of the state.
        energy_final: sum M_i^2 / (2 I_i) at T, shape (n,).
        status: :class:`~delaymap.status.Status` codes, shape (n,): 0 ok, 1 non-finite,
            2 blow-up (the member stopped there).
        plan: the step layout; bytes_per_member: memory held per member during the run.
        layout: the kernel layout that ran ("lanes" or "scalar").
        trajectories: for recorded members, {member index: DataFrame(t, and one column per
            state component, named by the geometry: M1, M2, M3 for the sphere models)}.
        lyapunov: with ``integrate_ensemble(lyapunov=True)``, the two largest Lyapunov
            exponents [1/time] (lambda1 >= lambda2, tangent to the sphere |M| = m, so the
            trivial zero exponent of |M| conservation is excluded), measured over the second
            half of [0, T] (the first half is the transient), shape (n, 2); else None.
        lyapunov_spread: standard error of those exponents [1/time] from the per-window
            (block) estimates of the second half, shape (n, 2); else None.
        last_window_mean, last_window_min, last_window_max: time mean and componentwise min
            and max of M over the last tenth of [0, T] (or the last window, if longer), shape
            (n, 3) (NaN for a member that stopped before it): the mean gives the axis the
            motion circles or rests on.
        section_m2: the Poincare section M2 = 0 (upward): (M1, M3) at each kept crossing,
            aligned with ``crossings``, shape (n, C, 2).
        crossings_m3, crossing_count_m3, section_m3: the same for the section M3 = 0
            (upward): times (n, C), count (n,), (M1, M2) there (n, C, 2). A cycle about any
            principal axis crosses at least one of the two sections.
        grid: where each member continues from to a longer horizon (a
            :class:`~delaymap.layouts.GridPoint`); model: the model integrated.
        t_stop: the time [time] a failed member stopped, shape (n,), NaN for members that ran
            to T; for a singular member the time its solution ends (the singular observable,
            checked at every RK stage with its delayed partner, crosses zero inside that step).
    """

    members: Members
    T: float
    final_state: np.ndarray
    window_angle: np.ndarray
    initial_angle: np.ndarray
    last_window_max_abs: np.ndarray
    crossings: np.ndarray
    crossing_count: np.ndarray
    norm_drift: np.ndarray
    energy_final: np.ndarray
    status: np.ndarray
    plan: StepPlan
    bytes_per_member: np.ndarray
    dtype: str
    arch: str
    layout: str
    stopped_early: bool = False
    trajectories: dict[int, pd.DataFrame] = field(default_factory=dict)
    lyapunov: np.ndarray | None = None
    lyapunov_spread: np.ndarray | None = None
    last_window_mean: np.ndarray | None = None
    last_window_min: np.ndarray | None = None
    last_window_max: np.ndarray | None = None
    section_m2: np.ndarray | None = None
    crossings_m3: np.ndarray | None = None
    crossing_count_m3: np.ndarray | None = None
    section_m3: np.ndarray | None = None
    t_start: float = 0.0
    grid: GridPoint | None = None
    model: object = None
    t_stop: np.ndarray | None = None

    @property
    def geometry(self):
        """The state geometry of the model integrated (names, amplitudes, sections)."""
        from .models.sphere import SPHERE

        return SPHERE if self.model is None else self.model.geometry

    @property
    def step_limited(self) -> np.ndarray:
        """Bool (n,): members whose step was shrunk below h for RK4 stability (step control)."""
        return self.plan.step_limited

    @property
    def status_name(self) -> np.ndarray:
        return np.array(status_labels(self.status))

    def features_frame(self) -> pd.DataFrame:
        """The features as one flat DataFrame, one row per member (members' columns first):
        the scalar features and the K window maxima; the section rings (crossing times and
        points) stay in the result, the classifier has read them (only their counts are
        columns)."""
        cols: dict[str, np.ndarray] = {}
        geo = self.geometry
        for name, values in zip(geo.names, self.final_state.T, strict=True):
            cols[f"{name}_T"] = values
        for k in range(self.window_angle.shape[1]):
            cols[f"win_angle_{k}"] = self.window_angle[:, k]
        cols["initial_angle"] = self.initial_angle
        for name, values in zip(geo.amplitude_names, self.last_window_max_abs.T, strict=True):
            cols[f"last_abs_{name}"] = values
        cols["crossing_count"] = self.crossing_count
        cols["norm_drift"] = self.norm_drift
        cols["energy_final"] = self.energy_final
        cols["status"] = self.status_name
        if self.model is not None and self.model.singular is not None:
            cols["t_singular"] = np.where(self.status == Status.SINGULAR, self.t_stop, np.nan)
        cols["h_member"] = self.plan.h
        cols["steps"] = self.plan.steps
        cols["step_limited"] = self.step_limited
        if self.lyapunov is not None:
            cols["lyapunov1"], cols["lyapunov2"] = self.lyapunov.T
            cols["lyapunov1_spread"], cols["lyapunov2_spread"] = self.lyapunov_spread.T
        if self.last_window_mean is not None:
            for name, arr in (("mean", self.last_window_mean), ("min", self.last_window_min),
                              ("max", self.last_window_max)):
                for c, comp in enumerate(geo.names):
                    cols[f"last_{name}_{comp}"] = arr[:, c]
            cols["crossing_count_m3"] = self.crossing_count_m3
        members = self.members.to_frame()
        return pd.concat([members, pd.DataFrame(cols, index=members.index)], axis=1)


def build_result(members: Members, inp: LaunchInputs, raw: RawFeatures, *, arch: str,
                 layout: str) -> EnsembleResult:
    """Decode a layout's raw features into an :class:`EnsembleResult`."""
    plan = inp.plan
    qmin, qmax = raw.qrange[:, 0], raw.qrange[:, 1]
    drift = np.maximum(np.abs(np.sqrt(qmax) - 1.0), np.abs(1.0 - np.sqrt(np.maximum(qmin, 0))))
    window_angle = key_to_angle(raw.win_key)
    window_angle[:, 0] = np.maximum(window_angle[:, 0], key_to_angle(inp.key0))
    trajectories = {}
    for slot, r in enumerate(inp.record):
        samples = raw.rec[slot]
        t = np.arange(samples.shape[0]) * inp.record_stride * plan.h[r]
        keep = np.isfinite(samples[:, 0]) & (t <= inp.T * (1 + 1e-12))
        trajectories[r] = pd.DataFrame(
            {"t": t[keep], **{name: samples[keep, c]
                              for c, name in enumerate(inp.model.geometry.names)}})
    return EnsembleResult(
        members=members, T=inp.T, final_state=raw.state, window_angle=window_angle,
        initial_angle=key_to_angle(inp.key0), last_window_max_abs=raw.last_amp,
        crossings=unroll_ring(raw.cross_t, raw.cross_n), crossing_count=raw.cross_n,
        norm_drift=drift, status=raw.status,
        energy_final=(energy(raw.state, members.inertia) if members.inertia is not None
                      else np.full(len(raw.state), np.nan)),
        plan=plan, bytes_per_member=raw.bytes_per_member, dtype=inp.dtype, arch=arch,
        layout=layout, stopped_early=raw.stopped, trajectories=trajectories,
        **lyapunov_exponents(raw.lyap_fit), **attractor_features(raw, inp.tables),
        t_start=inp.t_start, grid=raw.grid, model=inp.model, t_stop=raw.t_stop,
    )


def attractor_features(raw: RawFeatures, tables) -> dict:
    """Last-window mean, min, max and the two Poincare sections, as EnsembleResult keywords;
    ``tables``: the run's :class:`~delaymap.kernels.tables.StateTables`."""
    from .kernels.tables import section_columns

    ATTRACTOR = tables.attractor
    att = raw.attractor
    c = raw.cross_t.shape[1]
    cols = section_columns(c)
    sec = raw.sections
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = att[:, ATTRACTOR.span("msum")] / att[:, ATTRACTOR.at("span")][:, None]

    def ring_pairs(points, count):
        """(n, 2 C) ring of point pairs to oldest-first (n, C, 2)."""
        return unroll_ring(points.reshape(len(points), c, 2), count)

    return {
        "last_window_mean": mean,
        "last_window_min": att[:, ATTRACTOR.span("mmin")],
        "last_window_max": att[:, ATTRACTOR.span("mmax")],
        "section_m2": ring_pairs(sec[:, cols.span("p2")], raw.cross_n),
        "crossings_m3": unroll_ring(sec[:, cols.span("t3")], raw.cross3_n),
        "crossing_count_m3": raw.cross3_n,
        "section_m3": ring_pairs(sec[:, cols.span("p3")], raw.cross3_n),
    }


def lyapunov_exponents(lyap_fit: np.ndarray | None) -> dict:
    """Exponents and spreads from the kernels' least-squares sums (n, LYAP_FIT.size).

    lambda_q is the least-squares slope of the cumulative log growth L_q against the time of
    the renormalisations in the late half of the features' span; the spread is the standard
    deviation of the slopes of the LYAP_PARTS sub-spans over sqrt(LYAP_PARTS) (NaN where a
    sub-span holds fewer than 3 renormalisations). Returns the keyword arguments ``lyapunov``
    and ``lyapunov_spread`` of :class:`EnsembleResult`.
    """
    if lyap_fit is None:
        return {"lyapunov": None, "lyapunov_spread": None}
    from .kernels.tables import LYAP_FIT, LYAP_PARTS, LYAP_SUMS

    parts = lyap_fit[:, LYAP_FIT.span("sums")].reshape(len(lyap_fit), LYAP_PARTS, LYAP_SUMS)
    exps = _slopes(parts.sum(axis=1))
    sub = np.stack([_slopes(parts[:, j]) for j in range(LYAP_PARTS)], axis=1)
    enough = (parts[:, :, 0] >= 3).all(axis=1)
    with np.errstate(invalid="ignore"):
        spread = np.where(enough[:, None], np.std(sub, axis=1, ddof=1), np.nan) / np.sqrt(
            LYAP_PARTS)
    return {"lyapunov": exps, "lyapunov_spread": spread}


def _slopes(s: np.ndarray) -> np.ndarray:
    """Least-squares slopes of L_1, L_2 against x from sums (..., 7) = (n, Sx, Sxx, SL1, SxL1,
    SL2, SxL2): shape (..., 2), NaN with fewer than 2 points."""
    n, sx, sxx = s[..., 0], s[..., 1], s[..., 2]
    with np.errstate(invalid="ignore", divide="ignore"):
        den = n * sxx - sx * sx
        out = np.stack([(n * s[..., 4] - sx * s[..., 3]) / den,
                        (n * s[..., 6] - sx * s[..., 5]) / den], axis=-1)
    return np.where((n >= 2)[..., None] & (den > 0)[..., None], out, np.nan)


def angle_key(y: np.ndarray) -> np.ndarray:
    """The kernels' monotone key of the angle between M and e1, y of shape (n, 3)."""
    rho2 = y[:, 1] ** 2 + y[:, 2] ** 2
    s = rho2 / (rho2 + y[:, 0] ** 2)
    return np.where(y[:, 0] < 0, 2.0 - s, s)


def key_to_angle(key: np.ndarray) -> np.ndarray:
    """Inverse of :func:`angle_key`: the angle [rad] in [0, pi]."""
    key = np.clip(key, 0.0, 2.0)
    low = np.arcsin(np.sqrt(np.minimum(key, 1.0)))
    high = np.pi - np.arcsin(np.sqrt(np.clip(2.0 - key, 0.0, 1.0)))
    return np.where(key <= 1.0, low, high)


def unroll_ring(ring: np.ndarray, count: np.ndarray) -> np.ndarray:
    """Ring of the last C values (slot = index mod C) to oldest-first rows, NaN-padded (float64).

    ``ring`` (n, C, ...): the values of a row may be tuples (the trailing axes, moved together).
    A row that kept every value (count <= C) is already in order; only the wrapped rows are
    rotated.
    """
    n, c = ring.shape[:2]
    out = np.array(ring, dtype=np.float64)  # a copy (the conversion, if any, is exact)
    wrapped = np.nonzero(count > c)[0]
    if wrapped.size:
        idx = (count[wrapped, None] - c + np.arange(c)[None, :]) % c  # j-th oldest of C kept
        idx = idx.reshape(idx.shape + (1,) * (ring.ndim - 2))
        rows = ring[wrapped]
        out[wrapped] = np.take_along_axis(rows, np.broadcast_to(idx, rows.shape), axis=1)
    out[np.arange(c)[None, :] >= np.minimum(count, c)[:, None]] = np.nan
    return out
