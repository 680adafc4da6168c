"""The discretising front end: codes, episodes and the pipeline with the
hierarchy."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.exceptions import NotFittedError
from sklearn.pipeline import Pipeline
from sklearn.utils import estimator_checks as ec

from context_discovery import HierarchicalTransitionModel
from context_discovery.learning.discretize import ObservationCodebook, code_dtype

SMALL_HIERARCHY = {"n_clusters": (3, 2), "min_count": 0, "n_restarts": 1, "n_init": 1}


def blobs(n: int, seed: int = 0) -> np.ndarray:
    """``n`` float32 rows of 3 features around 4 well-separated centres, in
    runs of 10 (a sequence with transitions worth counting)."""
    rng = np.random.default_rng(seed)
    centres = np.array([[0, 0, 0], [5, 0, 0], [0, 5, 0], [0, 0, 5]], dtype=np.float32)
    which = np.repeat(rng.integers(4, size=n // 10 + 1), 10)[:n]
    return centres[which] + rng.normal(0, 0.1, size=(n, 3)).astype(np.float32)


@pytest.mark.parametrize(("n_codes", "dtype"), [(1, np.uint8), (64, np.uint8), (256, np.uint8),
                                                (257, np.uint16), (65_537, np.uint32)])
def test_code_dtype(n_codes: int, dtype: type) -> None:
    assert code_dtype(n_codes) == np.dtype(dtype)


def test_codes_are_the_nearest_centre_and_deterministic() -> None:
    x = blobs(2000)
    book = ObservationCodebook(n_codes=4, random_state=3).fit(x)
    codes = book.transform(x)
    assert codes.dtype == np.uint8 and codes.shape == (2000,)
    nearest = np.argmin(((x[:, None, :] - book.cluster_centers_[None]) ** 2).sum(-1), axis=1)
    np.testing.assert_array_equal(codes, nearest)
    again = ObservationCodebook(n_codes=4, random_state=3).fit(x)
    np.testing.assert_array_equal(again.cluster_centers_, book.cluster_centers_)
    # 4 clean blobs, 4 codes: one code per blob
    assert len(np.unique(codes)) == 4


def test_episodes_come_back_as_episodes() -> None:
    x = blobs(900)
    episodes = [x[:300], x[300:301], x[301:]]
    book = ObservationCodebook(n_codes=4).fit(episodes)
    out = book.transform(episodes)
    assert isinstance(out, list) and [len(e) for e in out] == [300, 1, 599]
    np.testing.assert_array_equal(np.concatenate(out), book.transform(x))


def test_max_samples_subsamples_the_fit_only() -> None:
    x = blobs(5000)
    book = ObservationCodebook(n_codes=4, max_samples=100).fit(x)
    assert book.cluster_centers_.shape == (4, 3) and book.n_features_in_ == 3
    assert book.transform(x).shape == (5000,)


def test_integer_input_is_read_as_float() -> None:
    x = np.round(blobs(500)).astype(np.int16)
    codes = ObservationCodebook(n_codes=4).fit_transform(x)
    assert codes.shape == (500,)


@pytest.mark.parametrize(("fitted", "given"), [(np.float64, np.float32),
                                                (np.float64, np.int64),
                                                (np.float32, np.float64),
                                                (np.float32, np.int64)])
def test_transform_converts_to_the_fitted_dtype(fitted: type, given: type) -> None:
    """A codebook fitted on one dtype codes another (k-means' own predict
    raised "Buffer dtype mismatch"), the same codes as the fitted dtype."""
    x = np.round(blobs(1000) * 2).astype(fitted)
    book = ObservationCodebook(n_codes=4, random_state=0).fit(x)
    assert book.cluster_centers_.dtype == np.dtype(fitted)
    codes = book.transform(x.astype(given))
    np.testing.assert_array_equal(codes, book.transform(x))
    episodes = book.transform([x[:10].astype(given), x[10:].astype(given)])
    np.testing.assert_array_equal(np.concatenate(episodes), codes)


def test_pipeline_with_the_hierarchy_end_to_end() -> None:
    x = blobs(3000)
    episodes = [x[:1500], x[1500:]]
    pipe = Pipeline([("codes", ObservationCodebook(n_codes=4)),
                     ("hierarchy", HierarchicalTransitionModel(**SMALL_HIERARCHY))])
    units = pipe.fit(episodes).transform(episodes)
    assert units.shape == (2, 3000) and units.dtype == np.int8  # the 2 levels' units
    contexts = pipe.predict(episodes)  # the pipeline's last step predicts: the contexts
    assert contexts.shape == (3000,) and contexts.dtype == np.int8
    codes = pipe.named_steps["codes"].transform(episodes)
    direct = HierarchicalTransitionModel(**SMALL_HIERARCHY).fit(codes)
    np.testing.assert_array_equal(units, direct.transform(codes))
    np.testing.assert_array_equal(contexts, direct.predict(codes))
    # the episode boundary is kept: the second episode starts without a unit
    assert units[0, 1500] == -1 and contexts[1500] == -1
    assert pipe.fit_transform(x).shape == (2, 3000)


def test_not_fitted_and_clone() -> None:
    book = ObservationCodebook(n_codes=8, batch_size=100, max_samples=None, random_state=1)
    with pytest.raises(NotFittedError):
        book.transform(blobs(10))
    assert clone(book).get_params() == book.get_params()


API_CHECKS: list[Callable[..., object]] = [
    ec.check_no_attributes_set_in_init,
    ec.check_parameters_default_constructible,
    ec.check_get_params_invariance,
    ec.check_set_params,
    ec.check_estimator_cloneable,
    ec.check_estimator_repr,
    ec.check_estimator_sparse_tag,
    ec.check_estimator_sparse_array,
    ec.check_transformer_preserve_dtypes,
]


@pytest.mark.parametrize("check", API_CHECKS, ids=lambda c: c.__name__)
def test_api_check(check: Callable[..., object]) -> None:
    check("ObservationCodebook", ObservationCodebook(n_codes=2))
