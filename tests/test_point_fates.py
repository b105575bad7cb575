"""The multistability table: points whose initial histories reach different fates."""

from __future__ import annotations

import pandas as pd

from delaymap.point_fates import multistability_lines, multistability_table


def test_a_point_whose_tilts_end_differently_is_listed_with_its_counts():
    frame = pd.DataFrame({
        "lam": [0.3] * 6, "tau": [1.0, 1.0, 1.0, 1.2, 1.2, 1.2],
        "eps": [0.05, 0.5, 1.0] * 2,
        "fate": ["decayed", "decayed", "singular", "singular", "singular", "singular"]})
    table = multistability_table(frame, ["lam"])
    assert table.to_dict("records") == [{"lam": 0.3, "tau": 1.0, "members": 3, "n_fates": 2,
                                         "fates": "decayed (2); singular (1)"}]
    assert "1 points whose members" in "\n".join(multistability_lines(table, 3))
    assert "cannot be seen" in "\n".join(multistability_lines(table.iloc[:0], 1))
