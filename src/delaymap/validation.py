"""Input validation, in one place: every check raises :class:`DelaymapInputError` naming the
parameter, the value received and what is allowed (``"<name> = <value>: must be <allowed>"``).

Used by the members, the integrator, the theory, the spec and the CLI, so a bad value gets the
same message whichever door it came in by.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np

from .errors import DelaymapInputError, bad_value

__all__ = [
    "DelaymapInputError",
    "bad_value",
    "choice",
    "finite_array",
    "finite_number",
    "inertia_triple",
    "int_at_least",
    "int_in",
    "momentum",
    "not_subnormal",
    "perturbation",
    "positive_finite",
]


def finite_number(x: Any, name: str, *, lower: float | None = None, upper: float | None = None,
                  strict_lower: bool = False, allowed: str | None = None) -> float:
    """A finite float within [lower, upper] (or (lower, upper] with ``strict_lower``)."""
    if allowed is None:
        parts = ["a finite number"]
        if lower is not None:
            parts.append(f"{'>' if strict_lower else '>='} {lower:g}")
        if upper is not None:
            parts.append(f"<= {upper:g}")
        allowed = " ".join(parts)
    if isinstance(x, bool):
        raise bad_value(name, x, allowed)
    try:
        v = float(x)
    except (TypeError, ValueError, OverflowError):
        raise bad_value(name, x, allowed) from None
    if not math.isfinite(v):
        raise bad_value(name, x, allowed)
    not_subnormal(v, name)
    if lower is not None and (v < lower or (strict_lower and v == lower)):
        raise bad_value(name, x, allowed)
    if upper is not None and v > upper:
        raise bad_value(name, x, allowed)
    return v


# The smallest normal float64: the kernels flush subnormal values to zero (and so does the
# process's floating point after the first Taichi kernel), so a subnormal input would be read
# as 0 somewhere and as itself elsewhere.
TINY = float(np.finfo(np.float64).tiny)
# Largest window and crossing counts K, C (per-member tables grow with them).
MAX_FEATURES = 10_000
# The smallest size of an initial perturbation [rad] (the classifier's floor is 1e-12: a
# smaller one has nothing to follow).
MIN_EPS = 1e-10


def not_subnormal(v: float, name: str) -> float:
    """``v`` unless it is subnormal (0 < |v| < TINY)."""
    if 0.0 < abs(v) < TINY:
        raise bad_value(name, v, f"a normal float, of size >= {TINY:g} (subnormal values are "
                        f"flushed to zero by the kernels)")
    return v


def perturbation(values: Iterable[float], name: str) -> None:
    """Initial perturbation angles eps [rad]: MIN_EPS <= |eps| <= pi - MIN_EPS (eps = 0 is no
    perturbation, nothing to follow; |eps| = pi starts on the opposite equilibrium)."""
    for v in values:
        if not MIN_EPS <= abs(v) <= math.pi - MIN_EPS:
            raise bad_value(name, v, f"an angle with {MIN_EPS:g} <= |eps| <= pi - {MIN_EPS:g} "
                            f"[rad] (eps = 0 is no perturbation: nothing can be learned)")


def momentum(values: Iterable[float], name: str, i_max: float, T: float) -> None:
    """|M| values m [angular momentum]: m >= i_max / T, the run must last at least one
    rotation time I / m (below that the body barely turns within T, and m^2 underflows long
    before m reaches 0)."""
    low = i_max / T
    for v in values:
        if v < low:
            raise bad_value(name, v, f">= {low:.3g} (= I_max / T: the run must span at least "
                            f"one rotation time I / m, or nothing can be learned within T)")


def positive_finite(x: Any, name: str) -> float:
    """A finite float > 0."""
    return finite_number(x, name, lower=0.0, strict_lower=True,
                         allowed="a positive finite number")


def int_at_least(x: Any, name: str, lo: int) -> int:
    """An integer (not a bool) >= lo."""
    if isinstance(x, bool) or not isinstance(x, (int, np.integer)) or x < lo:
        raise bad_value(name, x, f"an integer >= {lo}")
    return int(x)


def int_in(x: Any, name: str, lo: int, hi: int) -> int:
    """An integer (not a bool) in [lo, hi]."""
    if isinstance(x, bool) or not isinstance(x, (int, np.integer)) or not lo <= x <= hi:
        raise bad_value(name, x, f"an integer in [{lo}, {hi}]")
    return int(x)


def choice(x: Any, name: str, options: Iterable[str]) -> str:
    """One of ``options`` (strings)."""
    options = tuple(options)
    if not isinstance(x, str) or x not in options:
        raise bad_value(name, x, f"one of {', '.join(options)}")
    return x


def finite_array(x: Any, name: str) -> np.ndarray:
    """A float64 array with every element finite."""
    try:
        arr = np.asarray(x, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise bad_value(name, x, "a real number or an array of real numbers") from None
    bad = ~np.isfinite(arr)
    if bad.any():
        raise bad_value(name, float(arr[bad].flat[0]), "finite")
    sub = (arr != 0) & (np.abs(arr) < TINY)
    if sub.any():
        not_subnormal(float(arr[sub].flat[0]), name)
    return arr


def inertia_triple(inertia: Any, name: str = "inertia") -> tuple[float, float, float]:
    """A triple (I1, I2, I3) of positive finite floats."""
    try:
        arr = np.asarray(inertia, dtype=float).reshape(-1)
    except (TypeError, ValueError, OverflowError):
        raise bad_value(name, inertia, "a triple (I1, I2, I3) of positive numbers") from None
    if arr.shape != (3,) or not np.all(np.isfinite(arr)) or not np.all(arr > 0):
        raise bad_value(name, inertia, "a triple (I1, I2, I3) of positive finite numbers")
    return float(arr[0]), float(arr[1]), float(arr[2])
