"""Coexisting attractors in a survey: the sphere-drawn history axis ([grid] histories), the
continuation stage ([run] continuation), the report's section, tables and figures.

Independent routes: the sphere draws are those of :func:`delaymap.basins.sphere_histories`
(themselves checked against the uniform distribution in test_basins.py); the members at rest on
-e1 and -e2 are rerun by the own numba integrator (:mod:`delaymap.independent`); the survey's
continuation tables are those of :func:`delaymap.continuation.continue_in_tau` run directly.
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from delaymap.basins import sphere_histories
from delaymap.cli import main
from delaymap.errors import DelaymapInputError
from delaymap.report import write_report
from delaymap.spec import load_spec, spec_from_dict
from delaymap.store import load_survey
from delaymap.survey import run_survey
from delaymap.survey_continuation import continuation_delays, verified_continuation

# I = (1, 0.45, 0.9), alpha = 0.01, m = 4: eps = 0.05 returns to +e1, eps = 0.5 settles on -e1
# (its mirror image), eps = 1.2 on +e2 at tau = 0.6 (test_fate_report.py).
INERTIA = [1.0, 0.45, 0.9]


def mirror_spec(histories=None, **run):
    grid = {"tau": [0.3, 0.6], "alpha": [0.01], "m": [4.0], "inertia": INERTIA}
    if histories is not None:
        grid["histories"] = histories
    return spec_from_dict({"grid": grid, "initial": {"eps": [0.05, 0.5, 1.2]},
                           "integration": {"T": 400.0, "h": 0.01},
                           "run": {"chunk_size": 4, **run}})


@pytest.fixture(scope="module")
def mirror(tmp_path_factory):
    out = tmp_path_factory.mktemp("mirror")
    run_survey(mirror_spec({"sphere": 6, "seed": 0}), out, progress=False)
    return out


@pytest.fixture(scope="module")
def cone_only(tmp_path_factory):
    out = tmp_path_factory.mktemp("cone")
    run_survey(mirror_spec(), out, progress=False)
    return out


def test_history_axis_keeps_the_cone_ids_and_appends_the_sphere_draws():
    plain, spec = mirror_spec(), mirror_spec({"sphere": 5, "seed": 7})
    assert spec.histories_per_point == 8 and spec.n_members == 2 * 8
    assert spec.shape == (2, 1, 1, 1, 8) and plain.shape == (2, 1, 1, 1, 3, 1)
    ids = np.arange(spec.n_members)
    frame = spec.members(ids)
    point, history = np.divmod(ids, 8)
    cone = history < 3
    expected = plain.members(point[cone] * 3 + history[cone])
    for col in ("tau", "alpha", "m", "I1", "I2", "I3", "eps", "psi"):
        np.testing.assert_array_equal(frame.loc[cone, col].to_numpy(), expected[col].to_numpy())
    eps, psi = sphere_histories(5, seed=7)
    np.testing.assert_array_equal(frame.loc[history == 3 + 2, "eps"], [eps[2]] * 2)
    np.testing.assert_array_equal(frame.loc[history == 3 + 4, "psi"], [psi[4]] * 2)
    assert list(spec.in_cone(ids)) == list(cone)
    assert spec.in_cone(np.array([spec.n_members + 5]))[0]  # refinement members: cone
    # without the key the spec (and its hash) is what it was; with it the hash changes
    assert mirror_spec(0).hash() == plain.hash() and "histories" not in plain.to_dict()["grid"]
    assert spec.hash() != plain.hash()
    assert mirror_spec({"sphere": 5, "seed": 8}).hash() != spec.hash()
    assert spec_from_dict(spec.to_dict()) == spec


@pytest.mark.parametrize("value, field", [
    (-1, "grid.histories"), (True, "grid.histories"), (2.5, "grid.histories"),
    ({"seed": 1}, "grid.histories.sphere"), ({"sphere": 3, "sed": 1}, "grid.histories.sed"),
    ({"sphere": 3, "seed": -2}, "grid.histories.seed"), (10**6, "grid.histories")])
def test_bad_history_axis_is_refused_naming_the_field(value, field):
    with pytest.raises(DelaymapInputError, match=field.replace(".", r"\.")):
        mirror_spec(value)


def test_bad_continuation_settings_are_refused():
    with pytest.raises(DelaymapInputError, match=r"run\.continuation.*up, down, both"):
        mirror_spec(continuation="sideways")
    with pytest.raises(DelaymapInputError, match=r"run\.continuation_stride"):
        mirror_spec(continuation="up", continuation_stride=0)
    with pytest.raises(DelaymapInputError, match=r"run\.continuation.*landau_lifshitz"):
        load_spec(preset="landau-lifshitz").replace(continuation="up")


def test_cli_flags_set_the_axis_and_the_stage(tmp_path, capsys):
    from delaymap.cli import build_parser
    from delaymap.cli_survey import overrides_from_args

    args = build_parser().parse_args(["survey", "--histories", "12", "--history-seed", "3",
                                      "--continuation", "down", "--continuation-stride", "2"])
    over = overrides_from_args(args)
    assert over["grid"]["histories"] == {"sphere": 12, "seed": 3}
    assert over["run"] == {"continuation": "down", "continuation_stride": 2}
    assert main(["survey", "--history-seed", "3", "--out", str(tmp_path / "a")]) == 2
    assert main(["survey", "--continuation", "sideways", "--out", str(tmp_path / "b")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and "--history-seed" in err[0] and "run.continuation" in err[1]
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_mirror_images_are_one_family_and_fractions_count_the_sphere(mirror):
    frame = load_survey(mirror)
    assert len(frame) == 2 * 9
    att = pd.read_csv(mirror / "tables" / "attractors.csv")
    assert list(att["histories"]) == [9, 9]
    multi = pd.read_csv(mirror / "tables" / "multistability.csv")
    # tau = 0.3: the cone's members rest on +e1 and on its mirror image -e1: two fates, one
    # attractor family (the member on -e1 is counted in e1's basin, not as another attractor)
    at = frame[frame["tau"] == 0.3]
    assert {"decayed", "equilibrium -e1"} <= set(at["fate"])
    assert 0.3 in set(multi["tau"])
    row = att[att["tau"] == 0.3].iloc[0]
    assert row["n_attractors"] == 1 and row["attractors"] == "equilibrium e1"
    row = att[att["tau"] == 0.6].iloc[0]
    assert row["n_attractors"] == 2 and set(row["attractors"].split("; ")) == {
        "equilibrium e1", "equilibrium e2"}
    fr = pd.read_csv(mirror / "tables" / "basin_fractions.csv")
    for tau, g in fr.groupby("tau"):
        assert g["histories"].sum() == 6
        np.testing.assert_allclose(g["fraction"].sum(), 1.0)
        sphere = frame[(frame["tau"] == tau) & (frame["member_id"] % 9 >= 3)]
        e1 = sphere["fate"].isin(["decayed", "equilibrium +e1", "equilibrium -e1"]).sum()
        got = g.loc[g["family"] == "equilibrium e1", "histories"].sum()
        assert got == e1
        p = g["fraction"].to_numpy()
        np.testing.assert_allclose(g["stderr"], np.sqrt(p * (1 - p) / 6))
    text = (mirror / "report.md").read_text()
    assert "## Coexisting attractors" in text and "6 constant histories drawn" in text
    assert "18 of 18 members finished" in text
    for name in ("multistability_map", "basin_fractions"):
        assert (mirror / "figures" / f"{name}.png").stat().st_size > 1000
        assert f"figures/{name}.png" in text


def test_the_rests_on_the_mirror_axes_are_real(mirror):
    """One member on -e1 and the one on -e2 rerun by the own numba integrator, longer."""
    from delaymap.independent import long_run, reference_fate

    frame = load_survey(mirror)
    for fate in ("equilibrium -e1", "equilibrium -e2"):
        r = frame[(frame["fate"] == fate)].iloc[0]
        run = long_run(tau=r["tau"], alpha=r["alpha"], m=r["m"], inertia=INERTIA,
                       eps=r["eps"], psi=r["psi"], T=1200.0, h=0.005)
        ref = reference_fate(run, r["m"])
        assert ref["name"] == fate, (fate, ref)


def test_sphere_histories_leave_the_linear_report_alone(mirror, cone_only):
    """Agreement, boundaries, secondary checks and the fate tables are about the cone: the
    same with and without the sphere-drawn histories."""
    for name in ("agreement", "boundary", "fates", "multistability", "secondary_check"):
        a = pd.read_csv(mirror / "tables" / f"{name}.csv")
        b = pd.read_csv(cone_only / "tables" / f"{name}.csv")
        pd.testing.assert_frame_equal(a, b, obj=name)
    assert not (cone_only / "tables" / "basin_fractions.csv").exists()
    att = pd.read_csv(cone_only / "tables" / "attractors.csv")
    assert list(att["n_attractors"]) == [1, 2]


def test_a_lost_sphere_chunk_is_recomputed_bit_for_bit(mirror, tmp_path):
    import shutil

    copy = tmp_path / "copy"
    shutil.copytree(mirror, copy)
    chunks = sorted((copy / "members").glob("*.parquet"))
    assert len(chunks) >= 4
    before = load_survey(mirror)
    chunks[-1].unlink()
    with pytest.warns(UserWarning, match="recomput"):
        run_survey(mirror_spec({"sphere": 6, "seed": 0}), copy, progress=False)
    pd.testing.assert_frame_equal(load_survey(copy), before)
    for name in ("attractors", "basin_fractions"):
        pd.testing.assert_frame_equal(pd.read_csv(copy / "tables" / f"{name}.csv"),
                                      pd.read_csv(mirror / "tables" / f"{name}.csv"))


# alpha = 0.25, m = 2: the primary cycle from tau* ~ 1.2 on, lost near 1.75 (test_basins.py).
CONT_GRID = {"tau": [0.0, 1.0, 1.3, 1.5, 1.7, 1.9], "alpha": [0.25], "m": [2.0],
             "inertia": [0.8, 0.5, 0.4]}


@pytest.fixture(scope="module")
def followed(tmp_path_factory):
    out = tmp_path_factory.mktemp("followed")
    spec = spec_from_dict({"grid": CONT_GRID, "integration": {"T": 150.0, "T_max": 450.0},
                           "run": {"continuation": "both"}})
    run_survey(spec, out, progress=False)
    return spec, out


def test_continuation_stage_is_continue_in_tau_on_every_row(followed):
    from delaymap.continuation import continue_in_tau

    spec, out = followed
    taus = continuation_delays(spec)
    np.testing.assert_array_equal(taus, [1.0, 1.3, 1.5, 1.7, 1.9])  # tau = 0 has no segment
    direct = continue_in_tau(tau=taus, alpha=0.25, m=2.0, inertia=(0.8, 0.5, 0.4),
                             eps=0.05, psi=0.0, direction="both", span=150.0, max_blocks=3)
    held = verified_continuation(out, spec)
    assert held is not None
    assert list(held.steps["fate"]) == list(direct.steps["fate"])
    # the stored CSV keeps CSV_DIGITS = 8 significant digits
    np.testing.assert_allclose(held.steps["lambda2"], direct.steps["lambda2"], rtol=1e-7)
    assert list(held.primary["kind"]) == list(direct.primary["kind"])
    run = json.loads((out / "run.json").read_text())["continuation"]
    assert run["direction"] == "both" and run["delays"] == 5 and run["max_blocks"] == 3
    text = (out / "report.md").read_text()
    assert "### The primary cycle's loss of stability" in text
    assert "figures/hysteresis.png" in text
    assert (out / "figures" / "hysteresis.png").stat().st_size > 1000


def test_stride_picks_every_kth_delay_and_the_last():
    spec = spec_from_dict({"grid": {**CONT_GRID, "tau": {"start": 0.0, "stop": 1.0,
                                                          "num": 11}},
                           "integration": {"T": 150.0},
                           "run": {"continuation": "up", "continuation_stride": 4}})
    np.testing.assert_allclose(continuation_delays(spec), [0.1, 0.5, 0.9, 1.0])


def test_a_tampered_continuation_table_is_never_reported_and_is_redone(followed, tmp_path):
    import shutil

    spec, out = followed
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    steps = copy / "continuation" / "steps.csv"
    good = steps.read_bytes()
    steps.write_bytes(good.replace(b"periodic", b"converging", 1))
    assert verified_continuation(copy, spec) is None
    write_report(copy)
    text = (copy / "report.md").read_text()
    assert "### The primary cycle's loss" not in text and "continuation sweeps" not in text
    run_survey(spec, copy, progress=False)  # the record no longer verifies: the stage reruns
    assert steps.read_bytes() == good
    assert "### The primary cycle's loss" in (copy / "report.md").read_text()


def test_an_interrupted_continuation_stage_keeps_the_grid_and_resumes(followed, tmp_path,
                                                                     monkeypatch):
    import shutil

    import delaymap.continuation as continuation
    from delaymap.survey import SurveyInterrupted

    spec, out = followed
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    shutil.rmtree(copy / "continuation")
    before = load_survey(copy)

    def interrupted(**kwargs):
        kwargs["on_step"](1, 5)
        raise KeyboardInterrupt

    monkeypatch.setattr(continuation, "continue_in_tau", interrupted)
    with pytest.raises(SurveyInterrupted, match="continuation stage.*resume with"):
        run_survey(spec, copy, progress=True)
    assert not (copy / "continuation").exists() or not any((copy / "continuation").iterdir())
    assert verified_continuation(copy, spec) is None
    monkeypatch.undo()
    run_survey(spec, copy, progress=False)
    pd.testing.assert_frame_equal(load_survey(copy), before)
    assert verified_continuation(copy, spec) is not None
