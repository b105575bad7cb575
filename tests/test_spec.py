"""The survey spec: defaults, TOML round trip, validation messages, CLI overrides, fuzzing."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from delaymap.cli import build_parser, main
from delaymap.cli_survey import overrides_from_args
from delaymap.errors import DelaymapInputError
from delaymap.spec import MAX_MEMBERS, SurveySpec, load_spec, spec_from_dict


def small(**changes) -> dict:
    d = {
        "grid": {"tau": {"start": 0.0, "stop": 2.0, "num": 5}, "alpha": [0.1, 0.3],
                 "m": [1.0, 2.0], "inertia": [0.8, 0.5, 0.4]},
        "integration": {"T": 20.0, "h": 0.05},
    }
    for key, value in changes.items():
        section, name = key.split("__")
        d.setdefault(section, {})[name] = value
    return d


def test_default_survey_is_meaningful():
    spec = load_spec()
    assert spec.n_members >= 2000
    assert len(spec.alpha) >= 3 and len(spec.m) >= 3
    assert min(spec.tau) == 0.0 and max(spec.tau) >= 2.0
    assert spec.out == "results/default"
    assert spec.T == 200.0 and spec.h == 0.01


def test_overnight_preset_about_a_million_members_with_their_fates():
    """The overnight job is the fates survey (issue 23, item 6): exponents on, the fate
    horizon at its 16 T default, the section tables wide enough to name period-k cycles, and
    refinement and continuation as in the default survey."""
    spec = load_spec(preset="overnight")
    assert 5e5 <= spec.n_members <= 2e6
    assert spec.lyapunov and spec.horizon_max == 16 * spec.T
    assert spec.n_crossings >= 128 and spec.refine >= 1 and spec.continuation == "both"


def test_members_grid_order_and_ids():
    spec = spec_from_dict(small())
    df = spec.members()
    assert len(df) == spec.n_members == 5 * 2 * 2
    assert (df["member_id"] == np.arange(20)).all()
    # C order: tau outermost, then alpha, then m
    assert df["tau"].tolist()[:4] == [0.0] * 4
    assert df["alpha"].tolist()[:4] == [0.1, 0.1, 0.3, 0.3]
    assert df["m"].tolist()[:2] == [1.0, 2.0]
    assert (spec.member_tau() == df["tau"].to_numpy()).all()
    sub = spec.members(np.array([7, 3]))
    assert sub["member_id"].tolist() == [7, 3]
    assert sub.reset_index(drop=True).equals(df.iloc[[7, 3]].reset_index(drop=True))


def test_toml_round_trip_keeps_values_and_hash(tmp_path):
    spec = spec_from_dict(small(grid__alpha=[0.1, 0.2, 0.35], initial__eps=[0.01, 0.05],
                                classify__rate_tol=0.01,
                                grid__inertia=[[0.8, 0.5, 0.4], [1.0, 0.7, 0.3]]))
    path = tmp_path / "s.toml"
    path.write_text(spec.to_toml())
    back = load_spec(path)
    assert back == spec and back.hash() == spec.hash()
    assert spec.shape == (5, 3, 2, 2, 2, 1)


def test_toml_round_trips_any_output_path(tmp_path):
    path = tmp_path / "s.toml"
    odd = '/data/é ü "quoted" \\ tab\t 日本'
    spec = spec_from_dict(small(run__out=odd))
    path.write_text(spec.to_toml(), encoding="utf-8")
    assert load_spec(path) == spec and load_spec(path).out == odd


def test_relative_run_out_is_relative_to_the_spec_file(tmp_path, monkeypatch):
    (tmp_path / "specs").mkdir()
    path = tmp_path / "specs" / "s.toml"
    path.write_text(spec_from_dict(small(run__out="../runs/a")).to_toml())
    monkeypatch.chdir("/")
    assert load_spec(path).out == str(tmp_path / "runs" / "a")
    assert load_spec().out == "results/default"  # a preset's is relative to the working dir


def test_hash_ignores_run_settings_but_not_science():
    spec = spec_from_dict(small())
    assert spec.replace(chunk_size=7).hash() == spec.hash()
    assert spec.replace(out="elsewhere").hash() == spec.hash()
    assert spec.replace(T=21.0).hash() != spec.hash()
    assert spec.replace(dtype="float32").hash() != spec.hash()
    other = spec_from_dict(small(classify__rate_tol=0.01))
    assert other.hash() != spec.hash()


@pytest.mark.parametrize(
    ("changes", "fragment"),
    [
        ({"integration__T": -1.0}, "integration.T = -1.0: must be > 0"),
        ({"integration__T": math.nan}, "integration.T = nan: must be a finite number"),
        ({"integration__h": math.inf}, "integration.h = inf"),
        ({"integration__h": 30.0}, "integration.h = 30.0: must be <= integration.T"),
        ({"integration__T": True}, "integration.T = True"),
        ({"integration__T": "200"}, "integration.T = '200'"),
        ({"integration__dtype": "float16"}, "integration.dtype = 'float16': must be one of"),
        ({"integration__arch": "tpu"}, "integration.arch = 'tpu'"),
        ({"integration__n_windows": 1}, "integration.n_windows = 1"),
        ({"run__chunk_size": 0}, "run.chunk_size = 0"),
        ({"run__chunk_size": 2.5}, "run.chunk_size = 2.5"),
        ({"run__out": ""}, "run.out = ''"),
        ({"report__enabled": 1}, "report.enabled = 1"),
        ({"grid__tau": [0.5, -0.1]}, "grid.tau = -0.1: must be >= 0"),
        ({"grid__tau": [0.5, 0.5]}, "grid.tau = [0.5, 0.5]: must be distinct values"),
        ({"grid__tau": [0.0, 1e-9]}, "grid.tau = 1e-09"),
        ({"grid__tau": []}, "grid.tau = []: must be a non-empty list"),
        ({"grid__tau": "0..2"}, "grid.tau = '0..2'"),
        ({"grid__tau": {"start": 0, "stop": 1}}, "grid.tau.num = None: must be given"),
        ({"grid__tau": {"start": 0, "stop": 1, "num": 0}}, "grid.tau.num = 0"),
        ({"grid__tau": {"start": 0, "stop": 1, "nmu": 3}}, "did you mean 'num'?"),
        ({"grid__alpha": [0.1, math.nan]}, "grid.alpha[1] = nan"),
        ({"grid__m": [1.0, 0.0]}, "grid.m = 0.0: must be > 0"),
        ({"grid__inertia": [0.8, 0.5]}, "grid.inertia = [0.8, 0.5]: must be a triple"),
        ({"grid__inertia": [0.8, -0.5, 0.4]}, "grid.inertia[1] = -0.5: must be > 0"),
        ({"grid__inertia": [[0.8, 0.5, 0.4], [1, 2]]}, "grid.inertia[1] = [1, 2]"),
        ({"grid__tua": 1.0}, "grid.tua = 'unknown key'"),
        ({"grid__tua": 1.0}, "did you mean 'tau'?"),
        ({"integraton__T": 1.0}, "did you mean 'integration'?"),
        ({"classify__rate_tl": 0.1}, "did you mean 'rate_tol'?"),
        ({"classify__rate_tol": -1.0}, "classify.rate_tol"),
        ({"classify__min_fit_windows": 2.5}, "classify.min_fit_windows = 2.5"),
        ({"initial__eps": {"start": 0.1, "stop": 0.1, "num": 3}}, "initial.eps.stop"),
        # what later stages (kernels, theory, report) need, checked up front
        ({"grid__alpha": [0.1, -0.2]}, "grid.alpha = -0.2: must be > 0"),
        ({"grid__alpha": [0.0]}, "grid.alpha = 0.0: must be > 0"),
        ({"grid__m": [1e200]}, "grid.m = 1e+200: must be <= 1e+06"),
        ({"grid__m": [400.0]}, "integration.h = 0.05: must be <= 0.000833 for m = 400"),
        ({"grid__inertia": [0.5, 0.8, 0.4]}, "grid.inertia = [0.5, 0.8, 0.4]: must be a "
                                             "triple with I1 > I2 and I1 > I3"),
        ({"grid__inertia": [0.8, 0.8, 0.4]}, "grid.inertia = [0.8, 0.8, 0.4]"),
        ({"grid__inertia": [0.8, 0.5, 0.8]}, "grid.inertia = [0.8, 0.5, 0.8]"),
        ({"grid__tau": [0.0, 1e17]}, "grid.tau = 1e+17: must be below"),
        ({"grid__tau": {"start": 0, "stop": 1e308, "num": 3}}, "grid.tau = 5e+307"),
        ({"grid__tau": {"start": -1e308, "stop": 1e308, "num": 3}},
         "grid.tau.stop = 1e+308: must be a range whose values are finite"),
        ({"run__out": "a\0b"}, "run.out = 'a\\x00b': must be a directory path"),
    ],
)
def test_invalid_fields_name_field_value_and_rule(changes, fragment):
    with pytest.raises(DelaymapInputError) as info:
        spec_from_dict(small(**changes))
    assert fragment in str(info.value)


def test_missing_and_oversized():
    d = small()
    del d["integration"]["T"]
    with pytest.raises(DelaymapInputError, match="integration.T = None: must be given"):
        spec_from_dict(d)
    n = 60_000
    big = small(grid__tau={"start": 0, "stop": 1, "num": n}, grid__alpha=list(range(n)))
    with pytest.raises(DelaymapInputError, match=f"at most {MAX_MEMBERS}"):
        spec_from_dict(big)
    with pytest.raises(DelaymapInputError, match=r"grid.alpha.num = 1000000000: .*100000\]"):
        spec_from_dict(small(grid__alpha={"start": 0, "stop": 1, "num": 10**9}))


def test_bad_files(tmp_path):
    with pytest.raises(DelaymapInputError, match="config = .*readable TOML"):
        load_spec(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[grid\ntau = 1")
    with pytest.raises(DelaymapInputError, match="valid TOML"):
        load_spec(bad)
    with pytest.raises(DelaymapInputError, match="preset = 'nightly'"):
        load_spec(preset="nightly")


def test_cli_flags_override_the_file(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(spec_from_dict(small()).to_toml())
    args = build_parser().parse_args([
        "survey", str(path), "--tau", "0", "1", "3", "--alpha", "0.2", "--m", "1.5",
        "--inertia", "1", "0.6", "0.5", "--inertia", "0.8", "0.5", "0.4", "--T", "30",
        "--h", "0.02", "--dtype", "float32", "--chunk-size", "9", "--eps", "0.1",
    ])
    spec = load_spec(args.config, overrides_from_args(args))
    assert spec.tau == (0.0, 0.5, 1.0) and spec.alpha == (0.2,) and spec.m == (1.5,)
    assert spec.inertia == ((1.0, 0.6, 0.5), (0.8, 0.5, 0.4))
    assert (spec.T, spec.h, spec.dtype, spec.chunk_size, spec.eps) == (
        30.0, 0.02, "float32", 9, (0.1,))
    args = build_parser().parse_args(["survey", "--tau-values", "0", "0.7"])
    assert load_spec(None, overrides_from_args(args)).tau == (0.0, 0.7)


@pytest.mark.parametrize(
    "argv",
    [
        ["survey", "--T", "-1"],
        ["survey", "--tau", "0", "1", "x"],
        ["survey", "--h", "nan"],
        ["survey", "--dtype", "float16"],
        ["survey", "--executor", "local", "--workers", "2"],
        ["survey", "--max-memory", "lots"],
        ["survey", "--max-memory", "1kB"],
        ["survey", "--preset", "overnight", "some.toml"],
        ["report", "/nonexistent/survey"],
    ],
)
def test_cli_errors_exit_2_with_one_line(argv, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("delaymap: error: ") and err.count("\n") == 1, err
    assert "Traceback" not in err


# Random configs: every section and key name (valid or near-valid), any TOML-like value.
_KEYS = ["grid", "initial", "integration", "run", "classify", "report", "tau", "alpha", "m",
         "inertia", "eps", "psi", "T", "h", "dtype", "arch", "n_windows", "n_crossings",
         "chunk_size", "out", "enabled", "features", "lyapunov", "rate_tol", "min_fit_windows",
         "start", "stop", "num",
         "tua", ""]
_scalars = st.one_of(
    st.none(), st.booleans(), st.integers(-10, 10**6), st.integers(),
    st.floats(allow_nan=True, allow_infinity=True), st.floats(-5, 5),
    st.sampled_from(["float64", "float32", "cpu", "cuda", "x", ""]), st.text(max_size=5),
)
_values = st.recursive(
    _scalars,
    lambda inner: st.one_of(st.lists(inner, max_size=5),
                            st.dictionaries(st.sampled_from(_KEYS), inner, max_size=4)),
    max_leaves=12,
)
_FIELDS = [("grid", "tau"), ("grid", "alpha"), ("grid", "m"), ("grid", "inertia"),
           ("initial", "eps"), ("initial", "psi"), ("integration", "T"), ("integration", "h"),
           ("integration", "dtype"), ("integration", "arch"), ("integration", "n_windows"),
           ("run", "chunk_size"), ("run", "out"), ("classify", "rate_tol"),
           ("classify", "min_fit_windows"), ("report", "enabled"), ("grid", "tua")]
# values of the right kind for some field, so that mutated configs are often valid
_plausible = st.one_of(
    st.floats(0.01, 10), st.integers(1, 50), st.booleans(), st.sampled_from(["float32", "cpu"]),
    st.lists(st.floats(0.01, 5), min_size=1, max_size=4, unique=True),
    st.fixed_dictionaries({"start": st.floats(0, 1), "stop": st.floats(1.5, 3),
                           "num": st.integers(2, 20)}),
)
_sections = st.dictionaries(st.sampled_from(_KEYS), _values, max_size=6)
_configs = st.one_of(
    st.dictionaries(st.sampled_from(_KEYS), st.one_of(_sections, _values), max_size=6),
    # mostly-valid configs with one field replaced by a random value
    st.tuples(st.sampled_from(_FIELDS), st.one_of(_plausible, _values)).map(
        lambda t: _mutate(*t[0], t[1])),
    _values,
)


def _mutate(section, key, value):
    d = small()
    d.setdefault(section, {})[key] = value
    return d


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_configs)
def test_random_configs_parse_or_raise_own_error(config):
    try:
        spec = spec_from_dict(config)
    except DelaymapInputError:
        return
    assert isinstance(spec, SurveySpec)
    assert 1 <= spec.n_members <= MAX_MEMBERS


def test_features_lyapunov_switch_round_trips_and_changes_the_hash(tmp_path):
    off = spec_from_dict(small())
    on = spec_from_dict(small(features__lyapunov=True))
    assert not off.lyapunov and on.lyapunov
    assert off.n_crossings == 128  # default: period-k names up to k = C / 2 = 64
    assert on.hash() != off.hash()
    # a spec without the switch keeps the hash it had before the [features] table existed
    assert "features" not in off.science() and "features" in on.science()
    path = tmp_path / "on.toml"
    path.write_text(on.to_toml())
    assert load_spec(path) == on
    assert off.replace(lyapunov=True) == on
    args = build_parser().parse_args(["survey", str(path.with_name("x.toml")), "--lyapunov"])
    assert overrides_from_args(args)["features"] == {"lyapunov": True}
    args = build_parser().parse_args(["survey"])
    assert "features" not in overrides_from_args(args)


@pytest.mark.parametrize(("changes", "fragments"), [
    ({"features__lyapunov": True, "integration__dtype": "float32"},
     ["features.lyapunov", "True", "float32", "float64"]),
    ({"features__lyapunov": 1}, ["features.lyapunov", "1", "true or false"]),
    ({"features__lyapunov": "yes"}, ["features.lyapunov", "yes", "true or false"]),
    ({"features__lyapunov_exponents": True},
     ["features.lyapunov_exponents", "unknown key", "did you mean 'lyapunov'"]),
])
def test_features_refusals_name_the_parameter(changes, fragments):
    with pytest.raises(DelaymapInputError) as info:
        spec_from_dict(small(**changes))
    for fragment in fragments:
        assert fragment in str(info.value), (fragment, str(info.value))


def test_survey_refuses_float32_lyapunov_before_writing(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    path = tmp_path / "s.toml"
    path.write_text(spec_from_dict(small()).to_toml())
    assert main(["survey", str(path), "--lyapunov", "--dtype", "float32",
                 "--out", str(tmp_path / "out"), "--no-progress"]) == 2
    assert "features.lyapunov" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()
