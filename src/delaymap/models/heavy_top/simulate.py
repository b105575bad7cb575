"""The one member ``delaymap simulate --model heavy_top`` integrates, reached through
:data:`delaymap.simulate.MODEL_MEMBERS`."""

from __future__ import annotations

from ...members import ModelMembers, make_model_members
from .summary import top_parameters


def one_member(*, tau, m, eps, psi, alpha=None, inertia=None, c=None
               ) -> tuple[ModelMembers, dict, str]:
    """The one-member table of the heavy top, validated (:func:`.summary.top_parameters`):
    ``alpha`` > 0, ``inertia`` (I1, I2, I3) > 0, ``c`` = M g l finite (> 0 upright, < 0
    hanging), m > 0; the history is the sleeping top tilted by ``eps`` about the horizontal
    axis at azimuth ``psi`` [rad].

    Returns the members, the parameters ``simulate_member`` reports (alpha, inertia, c) and
    the words a plot's title gives them.
    """
    alpha, inertia, c = top_parameters(alpha, inertia, c)
    members = make_model_members({"tau": [tau], "alpha": [alpha], "I1": [inertia[0]],
                                  "I2": [inertia[1]], "I3": [inertia[2]], "c": [c], "m": [m],
                                  "eps": [eps], "psi": [psi]})
    params = {"alpha": alpha, "inertia": list(inertia), "c": c}
    return members, params, f"alpha = {alpha:g}, c = {c:g}"
