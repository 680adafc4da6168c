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
from sklearn.utils import Tags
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


class _AsIfTwoD(H):
    """The estimator with tags that claim a 2-D ``X``, so that scikit-learn
    runs its data checks too (which then meet the 1-D symbol input)."""

    def __sklearn_tags__(self) -> Tags:
        tags = super().__sklearn_tags__()
        tags.input_tags.one_d_array, tags.input_tags.two_d_array = False, True
        return tags


_TWO_D = "feeds a 2-D feature matrix X; the input is one 1-D sequence of integer symbols"
_INT_SCHEDULE = ("sets n_clusters to an integer, as for a flat clusterer; the schedule is one "
                 "cluster count per level")
_WORDING = "expects scikit-learn's own error wording; the error names the observations instead"

#: Every data check that cannot apply to an estimator of symbol sequences, and why.
NOT_APPLICABLE: dict[str, str] = {
    **{name: _TWO_D for name in (
        "check_fit_score_takes_y", "check_estimators_overwrite_params",
        "check_estimators_fit_returns_self", "check_readonly_memmap_input",
        "check_n_features_in_after_fitting", "check_estimators_dtypes", "check_dtype_object",
        "check_pipeline_consistency", "check_estimators_nan_inf", "check_estimators_pickle",
        "check_f_contiguous_array_estimator", "check_transformer_data_not_an_array",
        "check_transformer_general", "check_dict_unchanged", "check_fit_idempotent",
        "check_fit_check_is_fitted", "check_n_features_in")},
    **{name: _INT_SCHEDULE for name in (
        "check_dont_overwrite_parameters", "check_methods_sample_order_invariance",
        "check_methods_subset_invariance", "check_fit2d_1sample", "check_fit2d_1feature",
        "check_fit1d", "check_fit2d_predict1d")},
    **{name: _WORDING for name in (
        "check_positive_only_tag_during_fit", "check_complex_data",
        "check_estimators_empty_data_messages")},
}


def test_every_check_that_applies_passes() -> None:
    model = _AsIfTwoD(n_clusters=(3, 2), min_count=0, n_restarts=1, n_init=1)
    results = ec.check_estimator(model, expected_failed_checks=NOT_APPLICABLE, on_fail=None)
    status = {r["check_name"]: r["status"] for r in results}
    # exactly the listed checks fail (as expected: "xfail"), every other check
    # passes or is skipped by scikit-learn itself (array API checks without
    # SCIPY_ARRAY_API); a listed check that starts to pass shows as "passed"
    assert {name for name, st in status.items() if st == "xfail"} == set(NOT_APPLICABLE)
    assert set(status.values()) <= {"passed", "xfail", "skipped"}
    passed = {name for name, st in status.items() if st == "passed"}
    assert {"check_estimators_unfitted", "check_fit_non_negative", "check_mixin_order",
            "check_transformers_unfitted", "check_estimator_sparse_array"} <= passed


def test_tags() -> None:
    tags = _model().__sklearn_tags__()
    assert tags.transformer_tags is not None and tags.transformer_tags.preserves_dtype == []
    assert tags.input_tags.one_d_array and not tags.input_tags.two_d_array
    assert tags.input_tags.positive_only and not tags.target_tags.required
