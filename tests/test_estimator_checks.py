"""scikit-learn's estimator checks.

The estimator's input is one sequence of non-negative integer symbols (or a
list of episodes), not a 2-D feature matrix, so its tags say
``one_d_array=True, two_d_array=False``; :func:`check_estimator` then skips
every check that feeds it a 2-D ``X`` (all the data checks: they cannot
apply). The checks that do not depend on the input, the API conventions,
are run one by one and must all pass.
"""

from __future__ import annotations

from collections.abc import Callable

import pytest
from sklearn.utils import estimator_checks as ec

from context_discovery.learning.hierarchy import HierarchicalTransitionModel as H

API_CHECKS: list[Callable[..., object]] = [
    ec.check_no_attributes_set_in_init,
    ec.check_parameters_default_constructible,
    ec.check_get_params_invariance,
    ec.check_set_params,
    ec.check_estimator_cloneable,
    ec.check_estimator_repr,
    ec.check_estimator_tags_renamed,
    ec.check_valid_tag_types,
    ec.check_estimator_sparse_tag,
]


def _model() -> H:
    return H(n_clusters=(3, 2), min_count=0, n_restarts=1, n_init=1)


@pytest.mark.parametrize("check", API_CHECKS, ids=lambda c: c.__name__)
def test_api_check(check: Callable[..., object]) -> None:
    check(type(_model()).__name__, _model())


def test_check_estimator_runs_and_skips_only_the_2d_checks() -> None:
    """It used to fail outright (no transformer tags)."""
    with pytest.warns(ec.SkipTestWarning, match="requires input"):
        results = ec.check_estimator(_model(), on_fail=None)
    assert all(r["status"] != "failed" for r in results)


def test_tags() -> None:
    tags = _model().__sklearn_tags__()
    assert tags.transformer_tags is not None and tags.transformer_tags.preserves_dtype == []
    assert tags.input_tags.one_d_array and not tags.input_tags.two_d_array
    assert tags.input_tags.positive_only and not tags.target_tags.required
