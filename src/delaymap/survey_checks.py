"""The checks a finished survey runs on itself, each recorded once per config in run.json.

:func:`write_error_sample`: the error gauge (a fixed sample of members rerun at h and h / 2);
:func:`write_secondary_check`: the continuation check of the secondary boundaries. Each writes
its table under DIR/tables/.
"""

from __future__ import annotations

from .spec import SurveySpec
from .store import SurveyStore


def write_error_sample(spec: SurveySpec, store: SurveyStore) -> dict:
    """The survey's error gauge (:func:`delaymap.accuracy.survey_error_sample`: a fixed sample
    of members rerun at h and h / 2): the per-member table to DIR/tables/error_sample.csv,
    the summary to run.json's ``error_sample`` (with the config hash it belongs to; skipped
    when run.json already holds one for this hash). Returns the summary."""
    import math

    from .accuracy import SAMPLE_SIZE, survey_error_sample
    from .atomic import atomic_csv

    run = store.read_run()
    held = run.get("error_sample")
    if isinstance(held, dict) and held.get("config_hash") == spec.hash():
        return held
    table, summary = survey_error_sample(spec, sample=SAMPLE_SIZE, seed=0)
    (store.root / "tables").mkdir(exist_ok=True)
    atomic_csv(table, store.root / "tables" / "error_sample.csv")
    summary = {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
               for k, v in summary.items()}
    run["error_sample"] = {**summary, "config_hash": spec.hash(),
                           "table": "tables/error_sample.csv",
                           "method": "Richardson, h vs h/2, on M(T)"}
    store.write_run(run)
    return run["error_sample"]


def write_secondary_check(spec: SurveySpec, store: SurveyStore) -> dict | None:
    """The continuation check of the survey's secondary boundaries
    (:mod:`delaymap.secondary`): the table to DIR/tables/secondary_check.csv, counts to
    run.json's ``secondary_check`` (with the config hash; skipped when run.json holds one for
    this hash). None for a model without a primary cycle or a store without final fates."""
    from . import secondary
    from .atomic import atomic_csv

    if spec.model != "rigid_body":
        return None
    run = store.read_run()
    held = run.get("secondary_check")
    if isinstance(held, dict) and held.get("config_hash") == spec.hash():
        return held
    cols = ["tau", "alpha", "m", "I1", "I2", "I3", "eps", "psi", "label", "growth_rate",
            "fate", "fate_converged", "horizon"]
    import pyarrow.parquet as pq

    from .store import load_survey, verified_chunk_paths

    _, paths, _ = verified_chunk_paths(store.root)
    if not paths or "fate_converged" not in pq.read_schema(paths[0]).names:
        return None
    frame = load_survey(store.root, columns=cols, refined=True)
    frame = frame[spec.in_cone(frame["member_id"].to_numpy())].reset_index(drop=True)
    table = secondary.check_rows(spec, secondary.candidates(frame))
    (store.root / "tables").mkdir(exist_ok=True)
    atomic_csv(table, store.root / "tables" / "secondary_check.csv")
    counts = table["verdict"].value_counts()
    run["secondary_check"] = {
        "config_hash": spec.hash(), "rows": int(len(table)),
        **{v: int(counts.get(v, 0)) for v in ("replaced", "coexists", "open")},
        "table": "tables/secondary_check.csv",
        "method": "member above each bracket restarted from the orbit of the member below"}
    store.write_run(run)
    return run["secondary_check"]
