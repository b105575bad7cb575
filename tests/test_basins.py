"""Basins over sphere-drawn initial histories (delaymap.basins, ``delaymap basins``).

Independent routes: the sphere draws against the uniform distribution's moments; the
bistability at alpha = 0.25, m = 2, tau = 1.65 (the primary symmetric cycle beside the cycle
crossing the equator) is the one the continuation's up and down sweeps show, and its histories
land in the same families under the own numba integrator (benchmarks/basin_convergence.py:
30 of 30); here one history of each family is rerun by that route.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from delaymap.attractor import fate_family
from delaymap.basins import UNSETTLED, attractor_family, basin_fractions, sphere_histories
from delaymap.cli import main
from delaymap.errors import DelaymapInputError

ROW = {"alpha": 0.25, "m": 2.0}


@pytest.fixture(scope="module")
def bistable():
    return basin_fractions(tau=[1.2, 1.65], histories=24, seed=0, **ROW)


def test_sphere_draws_are_uniform_and_a_larger_n_only_adds_draws():
    eps, psi = sphere_histories(4000, seed=3)
    u = np.stack([np.cos(eps), np.sin(eps) * np.cos(psi), np.sin(eps) * np.sin(psi)], axis=1)
    # uniform on the sphere: mean 0 and second moments 1/3 (standard errors ~0.009, ~0.005)
    assert np.abs(u.mean(axis=0)).max() < 0.04
    np.testing.assert_allclose((u**2).mean(axis=0), 1 / 3, atol=0.03)
    e16, p16 = sphere_histories(16, seed=3)
    np.testing.assert_array_equal(e16, eps[:16])
    np.testing.assert_array_equal(p16, psi[:16])
    assert not np.array_equal(sphere_histories(16, seed=4)[0], e16)


def test_mirror_images_are_one_family_and_open_fates_are_unsettled():
    assert attractor_family("limit cycle about +e1 (symmetric)", True) == \
        attractor_family("limit cycle about -e1 (symmetric)", True)
    assert attractor_family("equilibrium -e2", True) == "equilibrium e2"
    for fate in ("growing", "not settled", "non-finite"):
        assert attractor_family(fate, True) == UNSETTLED
    assert attractor_family("limit cycle about +e1 (symmetric)", False) == UNSETTLED


def test_one_attractor_below_and_two_coexisting_in_the_hysteresis_window(bistable):
    fr, att = bistable.fractions, bistable.attractors.set_index("tau")
    np.testing.assert_allclose(fr.groupby("tau")["fraction"].sum(), 1.0)
    assert att.loc[1.2, "n_attractors"] == 1
    assert att.loc[1.2, "attractors"] == "limit cycle about e1 (symmetric)"
    assert att.loc[1.65, "n_attractors"] == 2
    assert set(att.loc[1.65, "attractors"].split("; ")) == {
        "limit cycle about e1 (symmetric)", "limit cycle crossing the equator"}
    # no family name carries an axis sign: mirror images were merged
    assert not fr["family"].str.contains(r"[+-]e\d").any()


def test_each_coexisting_family_is_confirmed_by_the_independent_integrator(bistable):
    pytest.importorskip("numba")
    from delaymap.independent import long_run, reference_fate

    g = bistable.members[(bistable.members["tau"] == 1.65)
                         & (bistable.members["family"] != UNSETTLED)]
    for family, sub in g.groupby("family"):
        r = sub.iloc[0]
        run = long_run(tau=1.65, eps=float(r["eps"]), psi=float(r["psi"]), T=2000.0, h=0.005,
                       stride=2, **ROW)
        assert fate_family(reference_fate(run, ROW["m"])["name"]) == family


@pytest.mark.parametrize("kwargs, name", [
    ({"histories": 0}, "histories"), ({"histories": 2.5}, "histories"),
    ({"seed": -1}, "seed"), ({"tau": [1.0, 1.0]}, "tau"), ({"tau": [-1.0]}, "tau")])
def test_bad_input_names_the_parameter(kwargs, name):
    args = {"tau": [1.0], "histories": 4, **ROW, **kwargs}
    with pytest.raises(DelaymapInputError, match=name):
        basin_fractions(**args)


def test_cli_writes_the_tables_and_the_figure(tmp_path, capsys):
    out = tmp_path / "b"
    assert main(["basins", "--alpha", "0.25", "--m", "2", "--tau", "1.2", "--histories", "4",
                 "--out", str(out)]) == 0
    for name in ("basins.csv", "attractors.csv", "basin_members.csv", "basins.png"):
        assert (out / name).stat().st_size > 0
    assert len(pd.read_csv(out / "basin_members.csv")) == 4
    assert main(["basins", "--alpha", "0.25", "--m", "2", "--tau", "1", "--histories", "0",
                 "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "histories" in err[0]
