"""The report's sparse (grid point, family) counts against a dense count by definition."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from delaymap.report_attractors import family_pairs


@settings(max_examples=200, deadline=None)
@given(points=st.integers(1, 30), histories=st.integers(1, 4), families=st.integers(1, 7),
       cone=st.integers(0, 4), seed=st.integers(0, 2**31 - 1))
def test_family_pairs_count_each_point_and_family(points, histories, families, cone, seed):
    cone = min(cone, histories)
    rng = np.random.default_rng(seed)
    codes = rng.integers(-1, families, size=points * histories).astype(np.int16)  # -1: none
    digest = SimpleNamespace(family_codes=codes, families=[f"f{j}" for j in range(families)],
                             spec=SimpleNamespace(histories_per_point=histories))
    for columns in (slice(None), slice(0, cone), slice(cone, None)):
        dense = np.zeros((points, families), dtype=np.int64)
        for p, row in enumerate(codes.reshape(points, histories)[:, columns]):
            for c in row[row >= 0]:
                dense[p, c] += 1
        keys, counts = family_pairs(digest, columns)
        assert (np.diff(keys) > 0).all() and (counts > 0).all()
        rebuilt = np.zeros(points * families, dtype=np.int64)
        rebuilt[keys] = counts
        assert np.array_equal(rebuilt.reshape(points, families), dense)
