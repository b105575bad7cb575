"""The sections of a survey spec and the run settings every model shares.

:func:`read_tables` checks the sections' keys and fills in the defaults; :func:`shared_settings`
validates integration, features, run, classify and report into the spec's keyword arguments.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

from .choices import ARCHES, DTYPES
from .errors import DelaymapInputError, bad_value
from .spec_fields import check_key, integer, number
from .validation import MAX_FEATURES, choice

# Largest chunk: the kernel indexes the flat history table with int32.
MAX_CHUNK_SIZE = 2**22
# Most rounds of boundary refinement (delaymap.refine): brackets down to spacing / 2**10.
MAX_REFINE = 10
# run.continuation: no continuation stage, or the sweeps of delaymap.continuation to run.
CONTINUATION = ("off", "up", "down", "both")
# Default T_max: members whose fate is not final are continued up to this many times T.
T_MAX_FACTOR = 16.0

SECTIONS = {
    "grid": ("tau", "alpha", "m", "inertia"),
    "initial": ("eps", "psi"),
    "integration": ("T", "h", "dtype", "arch", "n_windows", "n_crossings", "T_max"),
    "features": ("lyapunov",),
    "run": ("chunk_size", "out", "refine", "continuation",
            "continuation_stride"),
    "classify": None,  # keys: the fields of ClassifierConfig
    "report": ("enabled",),
}
DEFAULTS = {
    "initial": {"eps": 0.05, "psi": 0.0},
    "integration": {"h": 0.01, "dtype": "float64", "arch": "cpu", "n_windows": 40,
                    "n_crossings": 128, "T_max": None},
    "features": {"lyapunov": False},
    "run": {"chunk_size": 4096, "out": None, "refine": 0, "continuation": "off",
            "continuation_stride": 1},
    "report": {"enabled": True},
}
REQUIRED = {"integration": ("T",)}


def read_tables(data: Mapping, grid: tuple) -> dict[str, dict]:
    """The spec's sections as dicts, keys checked (the grid's against ``grid`` = (allowed keys,
    required keys, defaults) of the model), required keys present, defaults filled in."""
    allowed, required, defaults = grid
    sections = {**SECTIONS, "grid": allowed}
    tables: dict[str, dict] = {}
    for section, table in data.items():
        check_key(section, list(sections) + ["model"], "config")
        if not isinstance(table, Mapping):
            raise bad_value(section, table, "a table")
        allowed = sections[section] if section != "classify" else classify_keys()
        for key in table:
            check_key(key, list(allowed), section)
        tables[section] = dict(table)
    for section, keys in {**REQUIRED, "grid": required}.items():
        for key in keys:
            if key not in tables.get(section, {}):
                raise bad_value(f"{section}.{key}", None, "given")
    for section, values in {**DEFAULTS, "grid": defaults}.items():
        tables[section] = {**values, **tables.get(section, {})}
    return tables


def shared_settings(tables: dict[str, dict]) -> dict[str, Any]:
    """The run settings every model shares (integration, features, run, classify, report),
    validated, as :class:`SurveySpec` keyword arguments."""
    integ, run = tables["integration"], tables["run"]
    dtype = choice(integ["dtype"], "integration.dtype", DTYPES)
    arch = choice(integ["arch"], "integration.arch", ARCHES)
    T = number(integ["T"], "integration.T", lo=0.0, lo_open=True)
    h = number(integ["h"], "integration.h", lo=0.0, lo_open=True)
    if h > T:
        raise bad_value("integration.h", h, f"<= integration.T = {T:g}")
    n_windows = integer(integ["n_windows"], "integration.n_windows", 2, MAX_FEATURES)
    n_crossings = integer(integ["n_crossings"], "integration.n_crossings", 2, MAX_FEATURES)
    T_max = integ["T_max"]
    if T_max is not None:
        T_max = number(T_max, "integration.T_max")
        if T_max < T:
            raise bad_value("integration.T_max", T_max, f">= integration.T = {T:g} (T_max = T: "
                            f"no longer horizon; default {T_MAX_FACTOR:g} T)")
    chunk_size = integer(run["chunk_size"], "run.chunk_size", 1, MAX_CHUNK_SIZE)
    refine = integer(run["refine"], "run.refine", 0, MAX_REFINE)
    continuation = choice(run["continuation"], "run.continuation", CONTINUATION)
    stride = integer(run["continuation_stride"], "run.continuation_stride", 1, 100_000)
    out = run["out"]
    if out is not None and not (isinstance(out, str) and out.strip() and "\0" not in out):
        raise bad_value("run.out", out, "a directory path (non-empty string, no NUL byte)")
    enabled = tables["report"]["enabled"]
    if not isinstance(enabled, bool):
        raise bad_value("report.enabled", enabled, "true or false")
    lyapunov = tables["features"]["lyapunov"]
    if not isinstance(lyapunov, bool):
        raise bad_value("features.lyapunov", lyapunov, "true or false")
    if lyapunov and dtype != "float64":
        raise bad_value("features.lyapunov", lyapunov, f"false with integration.dtype = "
                        f"{dtype!r} (the Lyapunov exponents need integration.dtype = "
                        f"'float64')")
    return {"T": T, "h": h, "dtype": dtype, "arch": arch, "n_windows": n_windows,
            "n_crossings": n_crossings, "T_max": T_max, "lyapunov": lyapunov,
            "chunk_size": chunk_size, "out": out, "report": enabled, "refine": refine,
            "continuation": continuation, "continuation_stride": stride,
            "classify": classify_table(tables.get("classify", {}))}


def classify_keys() -> tuple[str, ...]:
    from .classify import ClassifierConfig

    return tuple(f.name for f in dataclasses.fields(ClassifierConfig))


def classify_table(table: dict) -> tuple[tuple[str, Any], ...]:
    from .classify import ClassifierConfig

    types = {f.name: type(f.default) for f in dataclasses.fields(ClassifierConfig)}
    out = {}
    for key, value in table.items():
        name = f"classify.{key}"
        if types[key] is int:
            out[key] = integer(value, name, -(2**62), 2**62)
        elif types[key] is float:
            out[key] = number(value, name)
        elif types[key] is bool:
            if not isinstance(value, bool):
                raise bad_value(name, value, "true or false")
            out[key] = value
        else:
            out[key] = value
    try:
        ClassifierConfig(**out)
    except DelaymapInputError:
        raise
    except (TypeError, ValueError) as exc:
        raise bad_value("classify", out, f"valid classifier thresholds ({exc})") from None
    return tuple(sorted(out.items()))
