"""The heavy top's and Landau-Lifshitz's named fates against independent integrators, on members
no test uses, at twice the horizon and half the step.

    python benchmarks/fates_independent_check.py [PER_FATE] [SEED]

Heavy top: from the committed survey results/heavy-top (run ``delaymap survey --preset
heavy-top`` first), PER_FATE (default 2) seeded members of each named fate are integrated again
by the package's own numpy RK4 (``models/heavy_top/reference.py``: no kernel, no seam) to 2 T
at h / 2, and the fate's defining property is checked on the tilt of the figure axis over the
last half (cos tilt = Gamma3): sleeping / hanging spin: the tilt below 1e-3 rad; precessing:
its range below 0.5 degree; nutating: a range above that, the axis above the horizontal;
tumbling: the axis below the horizontal at some time. Landau-Lifshitz: the finite-tilt escapes
of results/landau-lifshitz/tables/basin.csv, each row's first escaping member and the smallest
tilt's member at the same delay, by scipy's DOP853 (method of steps, an event at cos theta =
1e-6) to 2 T or past the kernels' end: the escaping one must end singular (or leave the
equilibrium by more than 0.5 rad), the small tilt must decay; both ends are printed. Prints
each member and the count that agree.
"""

from __future__ import annotations

import sys

import numpy as np
import pandas as pd

from delaymap.method_of_steps import solve_model
from delaymap.models import MODELS
from delaymap.models.heavy_top import reference
from delaymap.models.heavy_top.fates import PRECESSION_RANGE_DEG, top_fates
from delaymap.spec import load_spec
from delaymap.store import load_survey

CHECKED = ("sleeping", "hanging spin", "precessing", "nutating", "tumbling")


def heavy_top_verdict(fate: str, tilt_deg: np.ndarray) -> bool:
    """Does the tilt [degree] over the last half show the named fate?"""
    lo, hi = float(tilt_deg.min()), float(tilt_deg.max())
    if fate in ("sleeping", "hanging spin"):
        return hi < np.degrees(1e-3)
    if fate == "precessing":
        return hi - lo < PRECESSION_RANGE_DEG and lo > 0.05
    if fate == "nutating":
        return hi - lo >= PRECESSION_RANGE_DEG and hi < 90.0
    return hi > 90.0  # tumbling


def check_heavy_top(per_fate: int, rng) -> tuple[int, int]:
    spec = load_spec(preset="heavy-top")
    frame = load_survey("results/heavy-top")
    frame["top_fate"] = top_fates(frame)
    model = MODELS["heavy_top"]
    agree = total = 0
    for fate in CHECKED:
        rows = frame[frame["top_fate"] == fate]
        for _, r in rows.iloc[rng.choice(len(rows), min(per_fate, len(rows)),
                                          replace=False)].iterrows():
            p = model.kernel_params(rows.loc[[r.name]])[0]
            y0 = model.geometry.initial_state(np.array([r["m"]]), np.array([r["eps"]]),
                                              np.array([r["psi"]]))[0]
            T = 2 * float(r["horizon"])
            tr = reference.integrate(y0, p, float(r["tau"]), T, h_max=spec.h / 2, stride=20)
            late = tr.t >= T / 2
            tilt = np.degrees(np.arccos(np.clip(tr.y[late, 5], -1, 1)))
            ok = heavy_top_verdict(fate, tilt)
            agree += ok
            total += 1
            print(f"heavy top {fate:13s} tau={r['tau']:.3f} c={r['c']:+g} I2={r['I2']:g} "
                  f"alpha={r['alpha']:g}: tilt {tilt.min():.4g}..{tilt.max():.4g} deg over "
                  f"[{T / 2:g}, {T:g}] -> {'agrees' if ok else 'DISAGREES'}")
    return agree, total


def check_ll_escapes() -> tuple[int, int]:
    spec = load_spec(preset="landau-lifshitz")
    basin = pd.read_csv("results/landau-lifshitz/tables/basin.csv")
    survey = load_survey("results/landau-lifshitz")
    model = MODELS["landau_lifshitz"]
    agree = total = 0
    for r in basin[np.isfinite(basin["tau_escape"])].to_dict("records"):
        for eps, must_escape in ((r["eps"], True), (min(spec.eps), False)):
            row = pd.DataFrame([{"tau": r["tau_escape"], "gamma": r["gamma"],
                                 "lambda": r["lambda"], "B": r["B"], "branch": r["branch"],
                                 "m": r["m"], "eps": eps, "psi": 0.0}])
            p = model.kernel_params(row)[0]
            y0 = model.geometry.initial_state(row["m"].to_numpy(), row["eps"].to_numpy(),
                                              row["psi"].to_numpy())[0]
            same = survey[np.isclose(survey["tau"], r["tau_escape"])
                          & np.isclose(survey["lambda"], r["lambda"])
                          & (survey["branch"] == r["branch"]) & np.isclose(survey["eps"], eps)]
            t_kernel = float(same["t_singular"].iloc[0])
            # twice T, and past the kernel's end where it found one (a slow escape)
            horizon = max(2 * spec.T, 1.25 * t_kernel) if np.isfinite(t_kernel) else 2 * spec.T
            t, y, t_end = solve_model(model, p, y0, float(r["tau_escape"]), horizon,
                                      return_stop=True, singular_at=1e-6)
            fine = np.isfinite(y[:, 0])
            angle = np.degrees(np.arccos(np.clip(y[fine, 0] / r["m"], -1, 1)))
            escaped = np.isfinite(t_end) or angle[-1] > np.degrees(0.5)
            ok = escaped == must_escape
            agree += ok
            total += 1
            print(f"Landau-Lifshitz lambda={r['lambda']:g} tau={r['tau_escape']:.3f} "
                  f"(tau*={r['tau_star']:.4f}) eps={eps:g}: "
                  f"{'ends at t=' + format(t_end, '.6g') if np.isfinite(t_end) else 'runs on'}"
                  f" (kernels: {t_kernel:.6g}), angle at the end {angle[-1]:.3g} deg -> "
                  f"{'agrees' if ok else 'DISAGREES'}")
    return agree, total


def main(argv: list[str]) -> int:
    per_fate = int(argv[1]) if len(argv) > 1 else 2
    rng = np.random.default_rng(int(argv[2]) if len(argv) > 2 else 2026)
    a1, n1 = check_heavy_top(per_fate, rng)
    a2, n2 = check_ll_escapes()
    print(f"heavy-top fates: {a1} of {n1} agree; Landau-Lifshitz escapes and their small-tilt "
          f"partners: {a2} of {n2} agree")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
