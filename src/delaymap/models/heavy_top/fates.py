"""What a heavy top does in the end, in the words of the top.

The tilt theta of the figure axis from the upward vertical is read off Gamma3 = cos theta (the
vertical seen from the body). From a member's classifier label and the range of Gamma3 over the
attractor's span (the late half of its last block):

- ``sleeping`` (c > 0) / ``hanging spin`` (c < 0) / ``steady spin`` (c = 0): it returns to the
  spin about the vertical figure axis (label converging);
- ``precessing``: a steady precession, the tilt constant (range below PRECESSION_RANGE_DEG);
- ``nutating``: the tilt oscillates and the figure axis stays above the horizontal;
- ``tumbling``: the figure axis swings below the horizontal and back;
- ``fallen over to hanging``: the figure axis ends pointing down (Gamma3 < HANGING_GAMMA3 over
  the whole span), the centre of mass below the support (c > 0); ``turned over`` for c < 0;
- otherwise the classifier's fate (blow-up, not settled, ...).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

# A steady precession: the tilt's range over the attractor's span below this [degree].
PRECESSION_RANGE_DEG = 0.5
# Gamma3 below this over the whole span: the figure axis points down (within 11.5 degrees).
HANGING_GAMMA3 = -0.98

FATES = ("sleeping", "hanging spin", "steady spin", "precessing", "nutating", "tumbling",
         "fallen over to hanging", "turned over")
MEANINGS = {
    "sleeping": "returns to the upright spin (the sleeping top)",
    "hanging spin": "returns to the spin hanging straight down",
    "steady spin": "returns to the spin about the vertical figure axis",
    "precessing": "precesses steadily: the figure axis circles the vertical at a fixed tilt",
    "nutating": "nutates: the tilt oscillates, the figure axis stays above the horizontal",
    "tumbling": "tumbles: the figure axis swings below the horizontal and back",
    "fallen over to hanging": "falls over and ends hanging, the figure axis pointing down",
    "turned over": "turns over, the figure axis ending up pointing up",
    # the classifier's words, for members whose fate is not one of the above
    "aperiodic": "moves without repeating within its horizon (no exponents measured)",
    "neutral": "undecided within T (the deviation neither grew nor decayed measurably)",
    "growing": "leaves the spin about the vertical, still small and growing at T",
    "not settled": "leaves the spin about the vertical and settles on nothing within its "
                   "horizon",
    "blow-up": "the integration failed (the state ran away)",
}


def top_fates(frame: pd.DataFrame) -> np.ndarray:
    """The fate of each member (strings, shape (n,)) from its columns c, label, fate,
    fate_converged, last_min_G3, last_max_G3 (a chunk's rows). The attractor's names need a
    final fate (two successive blocks agreed); a member still growing keeps the classifier's."""
    c = frame["c"].to_numpy(dtype=float)
    label = frame["label"].astype(str).to_numpy()
    g_lo = frame["last_min_G3"].to_numpy(dtype=float)
    g_hi = frame["last_max_G3"].to_numpy(dtype=float)
    with np.errstate(invalid="ignore"):
        t_lo = np.degrees(np.arccos(np.clip(g_hi, -1, 1)))
        t_hi = np.degrees(np.arccos(np.clip(g_lo, -1, 1)))
    rest = np.select([c > 0, c < 0], ["sleeping", "hanging spin"], "steady spin")
    bounded = frame["fate_converged"].to_numpy(dtype=bool) & np.isfinite(g_lo)
    return np.select(
        [label == "converging",
         bounded & (g_hi < HANGING_GAMMA3),
         bounded & (t_hi - t_lo < PRECESSION_RANGE_DEG),
         bounded & (t_hi < 90.0),
         bounded],
        [rest, np.where(c < 0, "turned over", "fallen over to hanging"), "precessing",
         "nutating", "tumbling"],
        frame["fate"].astype(str).to_numpy())
