"""The exact theory of one equilibrium of the regularised variant and of its precession cones,
as a JSON-able dict (``delaymap theory --model landau_lifshitz_regularised``).

The linear part is (2.4)'s (the same characteristic equation at M = +-m B/|B|, see
:mod:`.theory`): :func:`delaymap.models.landau_lifshitz.summary.ll_theory_report` without its
Hopf coefficients, which are (2.4)'s nonlinearity's (there subcritical; the variant's first
cone opens on the unstable side, supercritically). At a delay the precession cones come in
closed form with their exact orbital stability (:func:`.theory.rotating_waves`).
"""

from __future__ import annotations

import math

from ..landau_lifshitz.summary import ll_theory_report, ll_theory_table
from . import NAME
from . import theory as reg


def regularised_theory_report(gamma: float, lam: float, B: float, m: float,
                              branch: float | None = None, tau_max: float = 10.0,
                              tau: float | None = None) -> dict:
    """Stability of the equilibrium M = branch m B/|B| and, with ``tau`` [time] > 0, the
    precession cones there.

    Returns :func:`~delaymap.models.landau_lifshitz.summary.ll_theory_report`'s keys for the
    linear part (model: this variant's name; no ``hopf``, no ``rotating_waves``) and with
    ``tau``: ``cones`` [{angle [rad] from the equilibrium's axis, frequency [rad/time]
    (signed), period [time], stable (True, False or None where undecided), k (w tau = pi/2 +
    k pi)}], in angle order, and ``attracting_cone`` (the stable cone of smallest angle, or
    None).
    """
    out = ll_theory_report(gamma, lam, B, m, branch, tau_max, tau)
    out["model"] = NAME
    del out["hopf"]
    out.pop("rotating_waves", None)
    if tau is not None:
        waves = reg.rotating_waves(tau, gamma, lam, B, m, int(out["branch"])) if tau > 0 else []
        out["cones"] = [{"angle": w.angle, "frequency": w.frequency,
                         "period": 2 * math.pi / abs(w.frequency), "stable": w.stable,
                         "k": w.k} for w in waves]
        out["attracting_cone"] = next((c for c in out["cones"] if c["stable"]), None)
    return out


def regularised_theory_table(r: dict) -> str:
    """The report of :func:`regularised_theory_report` as readable text: (2.4)'s table of the
    linear part under this variant's heading, then the cones."""
    linear = {k: v for k, v in r.items() if k not in ("cones", "attracting_cone")}
    lines = ll_theory_table({**linear, "hopf": None, "rotating_waves": []}).splitlines()
    lines[0] = lines[0].replace("Landau-Lifshitz (2.4)",
                                "regularised Landau-Lifshitz (not the paper's 2.4)")
    if "cones" in r:
        lines.append("  precession cones (closed form, exact stability): " + (", ".join(
            f"{math.degrees(c['angle']):.4g} deg, period {c['period']:.5g}, "
            + {True: "stable", False: "unstable", None: "undecided"}[c["stable"]]
            for c in r["cones"]) or "none"))
    return "\n".join(lines)
