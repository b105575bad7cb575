"""The window count of ``delaymap simulate`` judged against the exact spectral abscissa.

For every model, members across the stability boundary (stable and unstable, several delays,
initial tilts eps = 0.05 and 1e-6) are integrated and classified as ``delaymap simulate``
does (:func:`delaymap.fates.run_fates`: T = 200, h = 0.01, the fate horizon up to 16 T) with
the window count K of four rules, and the fitted growth rate is compared with the exact
spectral abscissa s of the model's theory (its ``ABSCISSA`` hook):

- ``K=40``: the survey's fixed K (what simulate gave every model but the rigid body before);
- ``current``: the rigid body's rule before this check, FIT_WINDOWS = 40 windows in the
  linear regime t_lin = E / |s| (applied to Landau-Lifshitz at lambda = 0.1, |B| = 1,
  tau = 3, branch -1, eps = 0.05 it gives K = 454 and 0.0708 against s = 0.0785, where K = 40
  gives 0.0804);
- ``period``: ``current`` with windows no shorter than one period 2 pi / omega of the leading
  root (K <= T omega / (2 pi));
- ``new``: :func:`delaymap.classify.suggested_windows`.

Printed per model and rule: the median and the worst |growth_rate - s| [1/time] (a fit that
gives no rate counts as infinitely wrong), how many gave none, and the worst over the members
K = 40 fits at all; then, for the rigid body, the same over the members whose K the new rule
changed from the current one.

    python benchmarks/window_rule_check.py [--members]    # about 90 s on 2 cores
"""

from __future__ import annotations

import math
import sys
import time
import warnings

import numpy as np
import pandas as pd

from delaymap import theory as rigid_theory
from delaymap.classifier_config import ClassifierConfig
from delaymap.classify import ABSCISSAE, FIT_WINDOWS, MAX_WINDOWS, suggested_windows
from delaymap.fates import FateRun, run_fates
from delaymap.members import make_members, make_model_members
from delaymap.models.heavy_top import theory as top_theory
from delaymap.models.landau_lifshitz import theory as ll_theory
from delaymap.registry import resolve

T, H, MINIMUM = 200.0, 0.01, 40
EPS = (0.05, 1e-6)
RULES = ("K=40", "current", "period", "new")


def members_of(model: str) -> pd.DataFrame:
    """The benchmark's members of ``model``: a table of its columns, >= 40 rows."""
    rows = []
    if model == "rigid_body":
        for alpha, m, inertia in ((0.1, 1.0, (0.8, 0.5, 0.4)), (0.3, 1.5, (0.8, 0.5, 0.4)),
                                  (0.4, 1.1, (1.3, 0.9, 0.2))):
            taus = np.linspace(0.0, 4.9, 8) if inertia[0] == 0.8 else (0.0, 0.3, 0.9, 1.5)
            rows += [dict(tau=t, alpha=alpha, m=m, I1=inertia[0], I2=inertia[1],
                          I3=inertia[2], eps=e, psi=0.0) for t in taus for e in EPS]
    elif model.startswith("landau_lifshitz"):
        rows = [dict(tau=t, gamma=1.0, **{"lambda": lam}, B=1.0, branch=b, m=1.0, eps=e,
                     psi=0.0) for lam in (0.1, 0.3) for b in (-1.0, 1.0)
                for t in (0.0, 0.7, 1.9, 3.0, 4.3, 6.1) for e in EPS]
    else:
        rows = [dict(tau=t, alpha=a, I1=i[0], I2=i[1], I3=i[2], c=c, m=3.0, eps=e, psi=0.0)
                for a in (0.1, 0.2) for i in ((0.5, 0.5, 0.8), (0.5, 0.45, 0.8))
                for c in (1.0, -1.0) for t in (0.0, 0.55, 1.3) for e in EPS]
    return pd.DataFrame(rows)


def leading_frequency(model: str, r) -> float:
    """|Im| of the rightmost root [1/time] of the member's equilibrium (for ``period``)."""
    if model == "rigid_body":
        z = rigid_theory.rightmost_roots(r.tau, r.alpha, r.m, (r.I1, r.I2, r.I3), k=1)[0]
    elif model.startswith("landau_lifshitz"):
        if r.tau == 0:
            return abs(r.gamma * r.B)  # the roots sigma -+ i g
        z = ll_theory.rightmost_roots(r.tau, r.gamma, r["lambda"], r.B, r.m, r.branch, k=1)[0]
    else:
        z = top_theory.rightmost_roots(r.tau, r.alpha, (r.I1, r.I2, r.I3), r.m, r.c, k=1)[0]
    return abs(float(z.imag))


def current_rule(s: float, eps: float) -> int:
    """The rule before this check: FIT_WINDOWS windows in t_lin, bounded as now."""
    cfg = ClassifierConfig()
    eps = max(abs(eps), cfg.floor_angle)
    efolds = math.log(eps / cfg.floor_angle) if s < 0 else math.log(cfg.linear_max_angle / eps)
    k = math.ceil(FIT_WINDOWS * T / (max(efolds, 1.0) / abs(s))) if s != 0 else MINIMUM
    return int(max(min(k, MAX_WINDOWS, T / (4 * H)), MINIMUM))


def windows(model: str, table: pd.DataFrame) -> pd.DataFrame:
    """Per member: s, omega and K of every rule."""
    members = make_members(table) if model == "rigid_body" else make_model_members(table)
    s = np.asarray(resolve(ABSCISSAE[model])(members), dtype=float)
    out = table.assign(s=s, omega=[leading_frequency(model, r) for _, r in table.iterrows()])
    out["K=40"] = MINIMUM
    out["current"] = [current_rule(a, e) for a, e in zip(s, table["eps"], strict=True)]
    cap = np.floor(T * out["omega"] / (2 * math.pi)).astype(int)
    out["period"] = np.maximum(np.minimum(out["current"], cap), MINIMUM)
    out["new"] = [int(suggested_windows(members.take(np.array([i])), T, H, model=model)[0])
                  for i in range(len(table))]
    return out


def growth_rate(model: str, row: pd.Series, k: int) -> float:
    """The fitted growth rate [1/time] of one member at K = k, as simulate fits it."""
    table = pd.DataFrame([row])
    members = make_members(table) if model == "rigid_body" else make_model_members(table)
    run = FateRun(T=T, T_max=16 * T, h=H, n_windows=int(k), model=model)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        frame, _ = run_fates(members, run)
    return float(frame["growth_rate"].iloc[0])


def errors(model: str) -> pd.DataFrame:
    """|growth_rate - s| per member and rule (NaN: no rate)."""
    table = members_of(model)
    ks = windows(model, table)
    cols = list(table.columns)
    for i, row in ks.iterrows():
        done: dict[int, float] = {}
        for rule in RULES:
            k = int(row[rule])
            if k not in done:
                done[k] = growth_rate(model, row[cols], k)
            ks.loc[i, f"err {rule}"] = abs(done[k] - row["s"])
    return ks


def summary(err: pd.DataFrame, subset: np.ndarray | None = None) -> pd.DataFrame:
    """Median, worst, failures per rule (over ``subset`` of the members if given)."""
    rows = []
    fits_at_40 = np.isfinite(err["err K=40"].to_numpy())
    for rule in RULES:
        e = err[f"err {rule}"].to_numpy(dtype=float)
        worst_40 = np.max(e[fits_at_40]) if fits_at_40.any() else math.nan
        if subset is not None:
            e = e[subset]
        inf = np.where(np.isfinite(e), e, np.inf)
        rows.append({"rule": rule, "median": np.median(inf), "worst": np.max(inf),
                     "no rate": int((~np.isfinite(e)).sum()),
                     "worst where K=40 fits": worst_40 if subset is None else math.nan})
    return pd.DataFrame(rows)


def main(argv: list[str]) -> int:
    pd.set_option("display.width", 200)
    pd.set_option("display.float_format", lambda x: f"{x:.3g}")
    for model in ("rigid_body", "landau_lifshitz", "landau_lifshitz_regularised", "heavy_top"):
        t0 = time.perf_counter()
        err = errors(model)
        n_stable = int((err["s"] < 0).sum())
        print(f"\n{model}: {len(err)} members ({n_stable} stable, {len(err) - n_stable} "
              f"unstable), {time.perf_counter() - t0:.0f} s")
        print(summary(err).to_string(index=False))
        if model == "rigid_body":
            changed = (err["new"] != err["current"]).to_numpy()
            print(f"  the {int(changed.sum())} members whose K the new rule changed:")
            print(summary(err, changed).drop(columns="worst where K=40 fits")
                  .to_string(index=False))
        if "--members" in argv:
            show = ["tau", "eps", "s", "omega", *RULES, *(f"err {r}" for r in RULES)]
            print(err[show].to_string())
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv))
