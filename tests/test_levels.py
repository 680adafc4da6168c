"""One level: the pure fit, unit propagation, and the checked array round trip."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from propagation_reference import propagate_units_reference

from context_discovery.errors import FileFormatError
from context_discovery.learning import levels
from context_discovery.learning.hierarchy import HierarchicalTransitionModel


@pytest.mark.parametrize("seed", range(5))
def test_propagate_units_matches_the_reference(seed: int) -> None:
    rng = np.random.default_rng(seed)
    m = 60
    counts = sp.csr_array(sp.random(m, m, density=0.05, random_state=seed, format="csr") * 10)
    counts.data = np.ceil(counts.data)
    units = np.where(rng.random(m) < 0.3, rng.integers(0, 4, m), -1)
    np.testing.assert_array_equal(levels.propagate_units(counts, units),
                                  propagate_units_reference(counts, units))


def test_propagate_units_chain_and_isolated() -> None:
    # 0 - 1 - 2 - 3 in a chain, node 4 isolated; only node 0 has a unit
    counts = sp.csr_array(np.array([[0, 1, 0, 0, 0], [0, 0, 1, 0, 0], [0, 0, 0, 1, 0],
                                    [0, 0, 0, 0, 0], [0, 0, 0, 0, 0]]))
    out = levels.propagate_units(counts, np.array([2, -1, -1, -1, -1]))
    np.testing.assert_array_equal(out, [2, 2, 2, 2, 2])


def test_fit_level_is_pure() -> None:
    x = np.tile([0, 1, 2, 3, 2, 1], 40)
    data = levels.level_data(x, np.r_[True, np.zeros(x.size - 1, bool)], None)
    settings = levels.LevelSettings(3, None, "njw", "kmeans", "duration", 0, 2, 7)
    a, b = levels.fit_level(data, settings), levels.fit_level(data, settings)
    np.testing.assert_array_equal(a.units, b.units)
    assert a.n_units == 3 and a.n_events == x.size - 1
    with pytest.raises(AttributeError):
        settings.seed = 1  # type: ignore[misc]


def test_level_round_trip_and_checks() -> None:
    x = np.tile([0, 1, 2, 3, 2, 1, 4, 5], 40)
    lv = HierarchicalTransitionModel(n_clusters=(3, 2), min_count=0, n_restarts=1).fit(x).levels_[0]
    arrays = lv.to_arrays()
    back = levels.Level.from_arrays(arrays, "here")
    np.testing.assert_array_equal(back.units, lv.units)
    assert (back.counts != lv.counts).nnz == 0 and back.n_units == lv.n_units
    for name, bad in [("units", lv.units[:-1]), ("n_events", np.array(0)),
                      ("weights", -lv.weights), ("embedded", lv.embedded.astype(int)),
                      ("counts/data", lv.counts.data[:-1])]:
        with pytest.raises(FileFormatError, match=f"^here: .*{name.split('/')[0]}"):
            levels.Level.from_arrays({**arrays, name: bad}, "here")
