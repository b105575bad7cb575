"""The survey report: tables consistent with the members, figures written, words present."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from delaymap.cli import main
from delaymap.report_agreement import BAND_E_FOLDS, join_theory
from delaymap.spec import spec_from_dict
from delaymap.store import SurveyStore, load_survey
from delaymap.survey import run_survey


def test_report_tables_figures_and_cli(tmp_path, capsys):
    spec = spec_from_dict({
        "grid": {"tau": {"start": 0.0, "stop": 1.6, "num": 17}, "alpha": [0.2, 0.4],
                 "m": [1.0, 1.5], "inertia": [0.8, 0.5, 0.4]},
        "integration": {"T": 150.0, "h": 0.01},
    })
    out = run_survey(spec, tmp_path / "s", progress=False, report=True)
    report = (out / "report.md").read_text()
    for heading in ("## Summary", "## What becomes of the paper's claims", "## Boundary",
                    "## Confusion matrix", "## Errata"):
        assert heading in report
    joined = join_theory(load_survey(out), spec.T)
    assert (joined["in_band"] == (np.abs(joined["spectral_abscissa"]) * spec.T
                                  < BAND_E_FOLDS)).all()
    agreement = pd.read_csv(out / "tables" / "agreement.csv")
    total = agreement.iloc[-1]
    outside = joined[~joined["in_band"]]
    assert total["outside_band"] == len(outside)
    assert np.isclose(total["agreement_outside"], outside["agrees"].mean())
    assert f"{100 * outside['agrees'].mean():.2f}%" in report
    confusion = pd.read_csv(out / "tables" / "confusion.csv")
    assert confusion.select_dtypes("number").to_numpy().sum() == spec.n_members
    boundary = pd.read_csv(out / "tables" / "boundary.csv")
    assert len(boundary) == 4 and boundary["within_spacing"].all()
    errata = pd.read_csv(out / "tables" / "errata.csv")
    assert {"quantity", "paper_printed", "exact", "verdict"} <= set(errata.columns)
    for name in ("stability_map", "collapse", "bifurcation"):
        assert (out / "figures" / f"{name}.png").stat().st_size > 20_000
        assert (out / "figures" / f"{name}.pdf").exists()
    assert (out / "figures" / "examples.png").exists()
    members = pd.read_parquet(out / "members_theory.parquet")
    assert len(members) == spec.n_members
    assert (members["agrees"] == (members["predicted"] == members["simulated"])).all()
    # The CLI rewrites the same report, and leaves no temporary file behind; links planted at
    # the temporary names of old versions are neither followed nor removed.
    (out / "report.md").unlink()
    victim = tmp_path / "victim.txt"
    victim.write_text("not the report's")
    for planted in (out / "report.md.tmp", out / "tables" / "agreement.csv.tmp",
                    out / ".members_theory.parquet.tmp"):
        planted.symlink_to(victim)
    assert main(["report", str(out)]) == 0
    assert victim.read_text() == "not the report's"
    for planted in out.rglob("*.tmp"):
        assert planted.is_symlink()
        planted.unlink()
    assert capsys.readouterr().out.strip() == str(out / "report.md")
    assert (out / "report.md").read_text().split("\n")[:12] == report.split("\n")[:12]
    assert not [p for p in out.rglob("*.tmp")]
    assert SurveyStore(out).read_manifest()["report"] == "written"


def test_report_of_missing_survey_is_one_line(tmp_path, capsys):
    assert main(["report", str(tmp_path / "none")]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "must be a survey directory" in lines[0]


def test_example_trajectories_use_the_spec_dtype_and_arch(tmp_path, monkeypatch):
    import delaymap.integrate
    from delaymap.figures_members import plot_examples

    spec = spec_from_dict({
        "grid": {"tau": [0.5], "alpha": [0.3], "m": [1.5], "inertia": [0.8, 0.5, 0.4]},
        "integration": {"T": 5.0, "h": 0.01, "dtype": "float32"},
    })
    seen = {}

    def spy(members, **kwargs):
        seen.update(kwargs)
        raise RuntimeError("stop after the call")

    monkeypatch.setattr(delaymap.integrate, "integrate_ensemble", spy)
    picks = spec.members().assign(label="converging")
    with pytest.raises(RuntimeError, match="stop after the call"):
        plot_examples(picks, spec, tmp_path / "examples.png")
    assert seen["dtype"] == "float32" and seen["arch"] == spec.arch and seen["T"] == 5.0


def test_example_trajectories_have_the_bits_of_the_surveys_exponent_kernel():
    """The report's examples are re-integrated without exponents (the cheapest variant to
    compile in the report's worker): a recorded trajectory has the bits of the survey's lane
    kernel with exponents, also past a loss of stability and for a member whose step control
    shrinks the step."""
    from delaymap.integrate import integrate_ensemble
    from delaymap.members import make_members

    frame = pd.DataFrame(dict(tau=[0.4, 1.9, 3.6, 0.05], alpha=[0.3, 0.2, 0.1, 0.9],
                              m=[1.5, 2.5, 2.0, 20.0], I1=0.8, I2=0.5, I3=0.4, eps=0.2, psi=1.0))
    mem = make_members(frame)

    def run(lyapunov, layout):
        with pytest.warns(UserWarning, match="step shrunk below h"):  # member 3's
            r = integrate_ensemble(mem, T=60.0, h=0.01, record=[0, 1, 2, 3],
                                   lyapunov=lyapunov, layout=layout, record_stride=3)
        return r, [r.trajectories[i].to_numpy() for i in range(4)]

    survey, survey_traj = run(True, "lanes")
    example, example_traj = run(False, None)  # as plot_examples runs it
    assert int(np.asarray(survey.step_limited).sum()) >= 1  # the step control acted
    for a, b in zip(survey_traj, example_traj, strict=True):
        assert np.array_equal(a, b, equal_nan=True)


def test_markdown_tables_escape_pipes_in_text_cells():
    """|M| in a text cell (pandas' string dtype included) must not split the table's columns."""
    from delaymap.report_text import markdown_table

    frame = pd.DataFrame({"fate": ["invariant lost"], "meaning": ["lost |M| here"], "n": [3]})
    lines = markdown_table(frame).splitlines()
    assert all(line.count("|") - line.count("\\|") == 4 for line in lines), lines
    assert "lost \\|M\\| here" in lines[2]
