"""The report's figure helper (delaymap.figure_helper): the report drawn with it is the report one
process draws, byte for byte; beside the continuation stage none is started; a warning raised
there is warned again here; a broken helper leaves its figures to this process."""

from __future__ import annotations

import os
import shutil
import warnings

import pytest
from test_report_worker import SPEC, report_files

from delaymap import figure_helper
from delaymap.figure_helper import draw
from delaymap.report import write_report, write_report_files
from delaymap.spec import spec_from_dict
from delaymap.survey import run_survey


def test_the_report_drawn_with_the_helper_is_the_report_of_one_process(tmp_path, monkeypatch):
    one, two = tmp_path / "one", tmp_path / "two"
    run_survey(spec_from_dict(SPEC), two, progress=False)  # its report: with the helper
    shutil.copytree(two, one)
    started = []
    real = figure_helper.figure_helper

    def counted():
        started.append(1)
        return real()

    monkeypatch.setattr(figure_helper, "figure_helper", counted)
    write_report(two)
    assert started == [1]

    class Alone:  # no second process: every figure drawn here
        def __enter__(self):
            return None

        def __exit__(self, *exc):
            return False

    monkeypatch.setattr(figure_helper, "figure_helper", Alone)
    write_report(one)
    with_helper, alone = report_files(two), report_files(one)
    assert with_helper.keys() == alone.keys() and any(k.endswith("map.png") for k in alone)
    for name in alone:
        assert with_helper[name] == alone[name], name


def test_a_warning_raised_in_the_helper_is_warned_here():
    with figure_helper.figure_helper() as helper:
        assert helper is not None
        drawing = draw(helper, warnings.warn, "drawn there", RuntimeWarning)
        with pytest.warns(RuntimeWarning, match="drawn there"):
            assert drawing.result() is None
        assert draw(helper, os.getpid).result() != os.getpid()  # it ran in the helper


def test_a_broken_helper_leaves_its_figures_to_this_process():
    with figure_helper.figure_helper() as helper:
        helper.submit(os._exit, 1).exception()  # the helper's process ends
        assert draw(helper, os.getpid).result() == os.getpid()
    assert draw(None, os.getpid).result() == os.getpid()


def test_the_report_drawn_beside_the_continuation_stage_starts_no_helper(tmp_path, monkeypatch):
    """Beside the stage (the report's worker process) both cores are busy: no third process."""
    out = tmp_path / "survey"
    run_survey(spec_from_dict(SPEC), out, progress=False)
    before = report_files(out)
    started, ready = [], []
    monkeypatch.setattr(figure_helper, "figure_helper", lambda: started.append(1))
    write_report_files(out, lambda: ready.append(1))
    assert ready == [1] and started == [] and report_files(out) == before


def test_a_survey_of_more_members_than_the_bound_starts_no_helper(tmp_path, monkeypatch):
    out = tmp_path / "survey"
    run_survey(spec_from_dict(SPEC), out, progress=False)
    before = report_files(out)
    started = []
    monkeypatch.setattr(figure_helper, "figure_helper", lambda: started.append(1))
    n = spec_from_dict(SPEC).n_members
    monkeypatch.setattr(figure_helper, "FIGURE_HELPER_MAX_MEMBERS", n - 1)
    write_report(out)
    assert started == [] and report_files(out) == before
