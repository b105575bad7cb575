"""The fields of a survey spec one by one: numbers, integers, keys, grid axes, delays.

Each check raises :class:`~delaymap.errors.DelaymapInputError` naming the field (``grid.tau``),
the value and what is allowed; an unknown key gets the nearest valid one.
"""

from __future__ import annotations

import difflib
import math
import warnings
from collections.abc import Mapping
from typing import Any

import numpy as np

from .errors import DelaymapInputError, bad_value
from .plan import MIN_TAU_OVER_H, plan_steps
from .validation import finite_number, int_at_least

# Most values on one axis (an axis is held as a tuple of Python floats).
MAX_AXIS = 100_000
# Longest run per member: the kernel counts steps in int32.
MAX_STEPS = 2**31 - 2


def check_key(key: Any, allowed: list[str], where: str) -> None:
    if key in allowed:
        return
    near = difflib.get_close_matches(str(key), allowed, n=1, cutoff=0.5)
    hint = f" (did you mean {near[0]!r}?)" if near else ""
    prefix = "" if where == "config" else f"{where}."
    kind = "a section" if where == "config" else "a key"
    raise bad_value(f"{prefix}{key}", "unknown key",
                    f"{kind} among {', '.join(allowed)}{hint}")


def isnumber(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def number(x: Any, name: str, lo: float | None = None, lo_open: bool = False) -> float:
    """A TOML number (int or float, not a bool or a string) that is finite and >= / > lo."""
    if not isnumber(x):
        raise bad_value(name, x, "a finite number")
    v = finite_number(x, name)
    if lo is not None:
        finite_number(v, name, lower=lo, strict_lower=lo_open,
                      allowed=f"{'>' if lo_open else '>='} {lo:g}")
    return v


def integer(x: Any, name: str, lo: int, hi: int) -> int:
    """An int in [lo, hi] (not a bool, not a float)."""
    allowed = f"an integer in [{lo}, {hi}]"
    if not isinstance(x, int) or isinstance(x, bool) or x > hi:
        raise bad_value(name, x, allowed)
    try:
        return int_at_least(x, name, lo)
    except DelaymapInputError:
        raise bad_value(name, x, allowed) from None


def axis_size(value: Any, name: str) -> int:
    """Number of values an axis spec gives, checked without expanding it."""
    if isnumber(value):
        return 1
    if isinstance(value, Mapping):
        for key in value:
            check_key(key, ["start", "stop", "num"], name)
        for key in ("start", "stop", "num"):
            if key not in value:
                raise bad_value(f"{name}.{key}", None, "given (a range is {start, stop, num})")
        number(value["start"], f"{name}.start")
        number(value["stop"], f"{name}.stop")
        return integer(value["num"], f"{name}.num", 1, MAX_AXIS)
    if isinstance(value, (list, tuple)):
        if not value:
            raise bad_value(name, value, "a non-empty list")
        if len(value) > MAX_AXIS:
            raise bad_value(name, f"{len(value)} values", f"at most {MAX_AXIS}")
        return len(value)
    raise bad_value(name, value, "a number, a list of numbers or {start, stop, num}")


def grid_axis(value: Any, name: str) -> tuple[float, ...]:
    """Expand a validated-size axis spec to a tuple of distinct finite floats."""
    if isnumber(value):
        values = [number(value, name)]
    elif isinstance(value, Mapping):
        start, stop, num = value["start"], value["stop"], value["num"]
        if num == 1 and start != stop:
            raise bad_value(f"{name}.num", num, ">= 2 when start != stop")
        if num > 1 and start == stop:
            raise bad_value(f"{name}.stop", stop, "!= start when num > 1")
        with np.errstate(all="ignore"):
            values = np.linspace(float(start), float(stop), num).tolist()
        if not all(math.isfinite(v) for v in values):
            raise bad_value(f"{name}.stop", stop, "a range whose values are finite numbers")
    else:
        values = [number(v, f"{name}[{i}]") for i, v in enumerate(value)]
    if len(set(values)) != len(values):
        raise bad_value(name, values if len(values) < 10 else f"{len(values)} values",
                        "distinct values")
    return tuple(values)


def check_delays(tau: tuple[float, ...], T: float, h: float) -> None:
    """tau >= 0, no delay in (0, MIN_TAU_OVER_H h), and every delay's step counts fit int32."""
    if min(tau) < 0:
        raise bad_value("grid.tau", min(tau), ">= 0")
    tiny = [t for t in tau if 0 < t < MIN_TAU_OVER_H * h]
    if tiny:
        raise bad_value("grid.tau", tiny[0], f"0 or >= {MIN_TAU_OVER_H:g} * integration.h")
    shortest = min([t for t in tau if t > 0] + [h])
    if T / shortest > MAX_STEPS:
        raise bad_value("integration.T", T, f"at most {MAX_STEPS} steps of the shortest delay "
                        f"or h ({shortest:g})")
    check_steps(tau, T, h)


def check_steps(tau: tuple[float, ...], T: float, h: float) -> None:
    """Delay-step and step counts of every tau fit the kernels' int32 (see plan_steps)."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            plan_steps(np.asarray(tau, dtype=float), T, h)
    except DelaymapInputError as exc:
        name = "integration.T" if str(exc).startswith("T / h") else "grid."
        raise DelaymapInputError(f"{name}{exc}" if name == "grid." else
                                 f"integration.T = {T!r}: must give fewer than 2**31 steps per "
                                 f"member ({exc})") from None


def inertia_axis(value: Any) -> tuple[tuple[float, float, float], ...]:
    name = "grid.inertia"
    if not isinstance(value, (list, tuple)) or not value:
        raise bad_value(name, value, "a triple [I1, I2, I3] or a list of triples")
    triples = [value] if all(isnumber(v) for v in value) else value
    if len(triples) > MAX_AXIS:
        raise bad_value(name, f"{len(triples)} triples", f"at most {MAX_AXIS}")
    out = []
    for i, t in enumerate(triples):
        where = name if triples is not value else f"{name}[{i}]"
        if not isinstance(t, (list, tuple)) or len(t) != 3:
            raise bad_value(where, t, "a triple [I1, I2, I3] of positive numbers")
        triple = tuple(number(v, f"{where}[{j}]", lo=0.0, lo_open=True)
                       for j, v in enumerate(t))
        if not (triple[0] > triple[1] and triple[0] > triple[2]):
            raise bad_value(where, list(t), "a triple with I1 > I2 and I1 > I3 (the body "
                            "spins about its major axis; the theory needs I1 distinct)")
        out.append(triple)
    if len(set(out)) != len(out):
        raise bad_value(name, value, "distinct triples")
    return tuple(out)


def axis_dict(values: tuple[float, ...]) -> list[float] | dict[str, Any]:
    if len(values) > 2 and np.linspace(values[0], values[-1], len(values)).tolist() == list(values):
        return {"start": values[0], "stop": values[-1], "num": len(values)}
    return list(values)
