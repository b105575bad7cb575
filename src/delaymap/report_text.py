"""Text helpers of the reports, shared by every model's report: markdown tables, a list of
stability switches, the line on the survey's error sample."""

from __future__ import annotations

import pandas as pd


def format_switches(sw) -> str:
    """Stability switches [(tau, direction), ...] as "+1.23 -4.56" (+: lost, -: regained)."""
    return " ".join(f"{'+' if d > 0 else '-'}{x:.4g}" for x, d in sw) or "none"


def markdown_table(df: pd.DataFrame) -> str:
    """``df`` as a markdown table: floats to 6 significant digits, "|" in text escaped."""
    def fmt(x):
        if isinstance(x, float):
            return f"{x:.6g}"
        return x.replace("|", "\\|") if isinstance(x, str) else x

    def cells(col):
        textual = col.dtype == object or pd.api.types.is_string_dtype(col.dtype)
        return col.astype(object).map(fmt) if textual else col

    return df.apply(cells).to_markdown(index=False, floatfmt=".5g")


def error_sample_text(summary: dict | None, digest=None, *, state: str = "M(T)",
                      invariant: str = "|M| is conserved") -> str:
    """The report's line on the survey's error sample (run.json's ``error_sample``); ``state``
    names what is estimated, ``invariant`` what norm_drift checks (the model's words)."""
    if not summary or not summary.get("n"):
        return (f"Estimated global error of {state}: not measured (the survey has not "
                f"completed with this version; run.json holds no error_sample).")
    def g(x):
        return "nan" if x is None else f"{x:.3g}"

    return (f"Estimated global error of {state}: max {g(summary['max'])}, median "
            f"{g(summary['median'])} (relative to m: max {g(summary['max_relative'])}, "
            f"median {g(summary['median_relative'])}), on {_sampled(summary)} "
            f"(Richardson h vs h/2; tables/error_sample.csv){_worst_member_note(summary, digest)}. "
            f"norm_drift in the stored rows is an invariant check ({invariant}), not an "
            f"accuracy figure.")


def _sampled(summary: dict) -> str:
    """How many sampled members the estimate covers: all, or those whose run ended ok."""
    n, done = summary["n"], summary.get("n_estimated", summary["n"])
    if done == n:
        return f"{n} sampled members"
    return (f"{done} of {n} sampled members (the other {n - done} did not run to T with status "
            f"ok, so they have no estimate)")


def _worst_member_note(summary: dict, digest) -> str:
    """Which member gave the largest estimate, and a caution where its motion is chaotic."""
    worst = summary.get("worst_member")
    if worst is None or digest is None or not 0 <= worst < len(digest.fate_codes):
        return ""
    fate = str(digest.fate_of(digest.fate_codes[[worst]])[0])
    note = f"; the largest on member {worst} ({fate or 'not finished'})"
    if fate == "chaotic":
        note += (": on a chaotic orbit (lambda1 > 0) M(T) depends sensitively on every "
                 "rounding, so there the estimate measures that sensitivity, not the "
                 "integrator's accuracy; the median is the accuracy figure")
    return note


def step_control_text(n_limited: int, smallest: float, h: float, bound: str) -> str:
    """The report's step line: how many members ran at a step below h [time] and the smallest
    such step; a member's step is shrunk by the step control (:mod:`delaymap.stepcontrol`, to
    what ``bound`` says in words) or halved when its run lost the invariant
    (:mod:`delaymap.fates`)."""
    why = (f"shrunk by the step control, which bounds a member's step by {bound}, or halved "
           f"after a run that lost the invariant (delaymap.fates)")
    if not n_limited:
        return f"- Steps: no member ran at a step below h = {h:g} (none {why})."
    return (f"- Steps: {n_limited} members ran at a step below h = {h:g}, the smallest "
            f"{smallest:.3g} (column step_limited): {why}.")
