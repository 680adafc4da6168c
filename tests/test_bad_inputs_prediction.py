"""Bad inputs to prediction: the estimator's ``predict`` / ``predict_proba``
(the contexts) and ``predict_next_proba`` / ``log_likelihood`` / ``score``
(the next observation), ``NextObservationModel``,
``metrics.bits_per_step`` and the prediction arrays of a model file."""

from __future__ import annotations

import json
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from sklearn.exceptions import NotFittedError

from context_discovery import metrics
from context_discovery.errors import (
    CapacityError,
    FileFormatError,
    InvalidParameterError,
    InvalidTypeError,
    SequenceError,
)
from context_discovery.learning.hierarchy import HierarchicalTransitionModel as H
from context_discovery.learning.prediction import NextObservationModel as N

DIR = Path(tempfile.mkdtemp(prefix="cd-bad-prediction-"))
WALK = np.random.default_rng(0).integers(0, 4, 2_000)
MODEL = H(n_clusters=(4, 2), min_count=0, n_restarts=1).fit(WALK)
MODEL_PATH = MODEL.save(DIR / "model.npz")
PAPER = H(n_clusters=(4, 2), min_count=0, n_restarts=1, n_contexts=None).fit(WALK)
COUNTS = N().fit([0, 1, 0, 2, 0, 1], [[0, 0, 1, 1, 0, 0]])


def _variant(name: str, key: str, value: object | None) -> Path:
    """A copy of the model file with ``arrays/<key>`` replaced (None: removed)."""
    with np.load(MODEL_PATH, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    if value is None:
        del arrays[f"arrays/{key}"]
    else:
        arrays[f"arrays/{key}"] = np.asarray(value)
    np.savez(DIR / name, **arrays)
    return DIR / name


def _version(name: str, version: int) -> Path:
    with np.load(MODEL_PATH, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    meta = json.loads(str(arrays["__metadata__"]))
    meta["format_version"] = version
    arrays["__metadata__"] = np.array(json.dumps(meta))
    np.savez(DIR / name, **arrays)
    return DIR / name


BAD_INPUTS: list[tuple[str, Callable[[], object], type[BaseException], str]] = [
    ("score of a ragged episode", lambda: MODEL.score([[0, 1], [0, [1, 2]]]), SequenceError,
     r"observations: episode 1 must be a 1-D array of integers, got a ragged list"),
    ("log_likelihood of a ragged episode", lambda: MODEL.log_likelihood([[0, [1]], [2, 3]]),
     SequenceError, r"observations: episode 0 must be a 1-D array of integers"),
    ("predict_next_proba of ragged observations",
     lambda: MODEL.predict_next_proba([0, [1, 2]]),
     SequenceError, r"observations must be a 1-D array of integers, got a ragged list"),
    ("predict_proba of ragged observations", lambda: MODEL.predict_proba([0, [1, 2]]),
     SequenceError, r"observations must be a 1-D array of integers, got a ragged list"),
    ("predict of ragged observations", lambda: MODEL.predict([0, [1, 2]]),
     SequenceError, r"observations must be a 1-D array of integers, got a ragged list"),
    ("fit_chunks units of the wrong length",
     lambda: N().fit_chunks([(np.arange(4), np.zeros((1, 3), int))]), InvalidParameterError,
     r"units of piece 0 must have shape \(1, 4\), got \(1, 3\)"),
    ("fit_chunks levels changing between pieces",
     lambda: N().fit_chunks([(np.arange(4), np.zeros((1, 4), int)),
                             (np.arange(2), np.zeros((2, 2), int))]),
     InvalidParameterError, r"units of piece 1 must have shape \(1, 2\), got \(2, 2\)"),
    ("fit_chunks units below -1", lambda: N().fit_chunks([(np.arange(3), [[0, -2, 0]])]),
     InvalidParameterError, r"units of piece 0 must be units >= -1 .*got -2"),
    ("fit_chunks one step", lambda: N().fit_chunks([(np.arange(1), np.zeros((0, 1), int))]),
     InvalidParameterError, r"need at least two training steps, got 1"),
    ("fit_chunks negative symbols", lambda: N().fit_chunks([([0, -1], [[0, 0]])]),
     InvalidParameterError, r"observations of piece 0 must be non-negative integers, got -1"),
    # the estimator
    ("predict_next_proba before fit", lambda: H().predict_next_proba(WALK), NotFittedError,
     "not fitted"),
    ("predict_proba before fit", lambda: H().predict_proba(WALK), NotFittedError, "not fitted"),
    ("predict before fit", lambda: H().predict(WALK), NotFittedError, "not fitted"),
    ("predict_proba without a context layer", lambda: PAPER.predict_proba(WALK),
     InvalidParameterError, r"predict_proba needs a context layer, and this model has none "
                            r"\(n_contexts=None"),
    ("given='context' without a context layer", lambda: PAPER.score(WALK, given="context"),
     InvalidParameterError, r"given='context' needs a context layer"),
    ("score before fit", lambda: H().score(WALK), NotFittedError, "not fitted"),
    ("negative observation", lambda: MODEL.predict_next_proba(np.array([0, -1, 2])),
     SequenceError, r"non-negative integers, got -1"),
    ("negative observation, score", lambda: MODEL.score([np.array([0, 1]), np.array([-3, 1])]),
     SequenceError, r"non-negative integers, got -3"),
    ("float observations", lambda: MODEL.score(np.array([0.5, 1.0])), InvalidTypeError,
     r"observations"),
    ("2-D observations", lambda: MODEL.predict_next_proba(np.zeros((3, 2), dtype=int)),
     InvalidParameterError, r"observations"),
    ("2-D observations, predict_proba", lambda: MODEL.predict_proba(np.zeros((3, 2), dtype=int)),
     InvalidParameterError, r"observations"),
    # given names a level (the contexts are "context", no longer level n_levels_)
    ("given above the top", lambda: MODEL.predict_next_proba(WALK, given=2),
     InvalidParameterError, r"given must be a level in \[-2, 1\] .*got 2"),
    ("given below the bottom", lambda: MODEL.score(WALK, given=-3),
     InvalidParameterError, r"given must be a level in \[-2, 1\] .*got -3"),
    ("given a float", lambda: MODEL.log_likelihood(WALK, given=1.0),  # type: ignore[arg-type]
     InvalidTypeError, r"given must be 'predict', 'context', a level or None, got float 1.0"),
    ("given a bool", lambda: MODEL.log_likelihood(WALK, given=True),
     InvalidTypeError, r"given must be .*got bool True"),
    ("given an unknown word", lambda: MODEL.score(WALK, given="top"),  # type: ignore[arg-type]
     InvalidParameterError, r"given must be 'predict', 'context', a level or None, got 'top'"),
    ("score of one step", lambda: MODEL.score(np.array([1])), InvalidParameterError,
     r"no step to predict"),
    ("score of one-step episodes", lambda: MODEL.score([np.array([1]), np.array([2])]),
     InvalidParameterError, r"no step to predict"),
    # NextObservationModel
    ("alpha zero", lambda: N(alpha=0.0), InvalidParameterError, r"alpha must be positive, got 0.0"),
    ("beta negative", lambda: N(beta=-1.0), InvalidParameterError,
     r"beta must be positive, got -1.0"),
    ("beta nan", lambda: N(beta=float("nan")), InvalidParameterError, r"beta must be positive"),
    ("fit on one step", lambda: N().fit([3]), InvalidParameterError,
     r"at least two training steps, got 1"),
    ("fit on negative symbols", lambda: N().fit([0, -2, 1]), InvalidParameterError,
     r"observations must be non-negative integers, got -2"),
    ("units of the wrong length", lambda: N().fit([0, 1, 0], [[0, 1]]), InvalidParameterError,
     r"units\[0\] must have shape \(3,\)"),
    ("units below -1", lambda: N().fit([0, 1, 0], [[0, -2, 1]]), InvalidParameterError,
     r"units\[0\] must be units >= -1 .*got -2"),
    ("float units", lambda: N().fit([0, 1, 0], [[0.0, 1.0, 0.0]]), InvalidTypeError,
     r"units\[0\] must hold integers"),
    ("starts not bool", lambda: N().fit([0, 1, 0], starts=[1, 0, 0]), InvalidTypeError,
     r"starts must be a bool array"),
    ("starts of the wrong length", lambda: N().fit([0, 1, 0], starts=np.zeros(2, bool)),
     InvalidParameterError, r"starts must have shape \(3,\)"),
    ("proba before fit", lambda: N().proba([0, 1]), InvalidParameterError, r"not fitted"),
    ("level out of range", lambda: COUNTS.proba_of([0, 1], [0, 0], level=1),
     InvalidParameterError, r"level must be in \[0, 0\], got 1"),
    ("level without units", lambda: COUNTS.proba([0, 1], level=0), InvalidParameterError,
     r"units are needed to predict at level 0"),
    ("test units of the wrong length", lambda: COUNTS.proba([0, 1, 0], [0, 0], level=0),
     InvalidParameterError, r"units must have shape \(3,\)"),
    ("too many unit rows", lambda: COUNTS.proba_of_levels([0, 1], [[0, 0], [0, 0]]),
     InvalidParameterError, r"units must have 1 rows \(one per level\), got 2"),
    ("negative test symbol", lambda: COUNTS.proba_of([0, -1]), InvalidParameterError,
     r"observations must be non-negative integers, got -1"),
    # metrics.bits_per_step uses the same model
    ("bits_per_step: units below -1", lambda: metrics.bits_per_step(
        np.array([0, 1, 0]), np.array([0, -5, 0]), np.array([0, 1]), np.array([0, 0])),
     InvalidParameterError, r"units\[0\] must be units >= -1 .*got -5"),
    ("bits_per_step: negative observation", lambda: metrics.bits_per_step(
        np.array([0, 1, 0]), np.array([0, 0, 0]), np.array([0, -1]), np.array([0, 0])),
     InvalidParameterError, r"observations must be non-negative integers, got -1"),
    # model files
    ("model file of version 2", lambda: H.load(_version("v2.npz", 2)), FileFormatError,
     r"format version 2 .*reads format version 4 only"),
    ("prediction arrays missing", lambda: H.load(_variant(
        "no-vocab.npz", "prediction/vocabulary", None)), FileFormatError,
     r"incomplete: missing arrays \[.prediction/vocabulary.\]"),
    ("vocabulary not increasing", lambda: H.load(_variant(
        "vocab.npz", "prediction/vocabulary", [0, 2, 1, 3])), FileFormatError,
     r"prediction: vocabulary must be .*strictly increasing"),
    ("vocabulary of the wrong size", lambda: H.load(_variant(
        "vocab5.npz", "prediction/vocabulary", [0, 1, 2, 3, 4])), FileFormatError,
     r"prediction counts do not match"),
    ("zero pair count", lambda: H.load(_variant(
        "zero.npz", "prediction/pair_counts",
        np.zeros_like(MODEL.next_observation_model_.pair_counts_))), FileFormatError,
     r"pair_counts must be >= 1"),
    ("pair key out of range", lambda: H.load(_variant(
        "key.npz", "prediction/pair_keys", np.r_[MODEL.next_observation_model_.pair_keys_[:-1],
                                                 10**6])), FileFormatError,
     r"pair_keys must be strictly increasing in \[0, 20\)"),
    ("level counts of the wrong shape", lambda: H.load(_variant(
        "lvl.npz", "prediction/level0/counts", [1, 2])), FileFormatError,
     r"level0/counts has shape \(2,\)"),
    ("too many counted transitions", lambda: H.load(_variant(
        "many.npz", "prediction/level1/counts",
        np.full_like(MODEL.next_observation_model_.level_counts_[1], 10**6))), FileFormatError,
     r"level 1 counts more transitions than the flat model"),
    ("fewer prediction levels", lambda: H.load(_variant(
        "nlev.npz", "prediction/n_levels", 1)), FileFormatError,
     r"prediction counts do not match the levels"),
    ("alpha not positive", lambda: H.load(_variant("alpha.npz", "prediction/alpha", 0.0)),
     FileFormatError, r"alpha and beta must be positive"),
]


@pytest.mark.parametrize(("call", "error", "match"), [row[1:] for row in BAD_INPUTS],
                         ids=[row[0] for row in BAD_INPUTS])
def test_bad_input(call: Callable[[], object], error: type[BaseException], match: str) -> None:
    with pytest.raises(error, match=match):
        call()


@pytest.mark.parametrize("method", ["score", "log_likelihood", "predict_next_proba"])
@pytest.mark.parametrize("given", ["predict", -1, None, 0])
def test_prediction_checks_its_memory_first(monkeypatch, method: str, given: object) -> None:
    # issue #26 row 12: 40M steps under a 1 GB limit gave numpy's MemoryError
    # at 2.4 GB; the working memory is checked before the units are made
    monkeypatch.setenv("CONTEXT_DISCOVERY_MEMORY_LIMIT", "5000000")
    walk = np.tile(WALK, 50)  # 100,000 steps: 12 MB
    with pytest.raises(CapacityError, match=r"observations=100000 needs 12\.0 MB \(24 bytes "
                                            r"per step to predict"):
        getattr(MODEL, method)(walk, given=given)


def test_predict_proba_checks_its_memory_first(monkeypatch) -> None:
    # the posteriors (n, n_contexts) and their per-event rows, before the units
    monkeypatch.setenv("CONTEXT_DISCOVERY_MEMORY_LIMIT", "2000000")
    walk = np.tile(WALK, 50)
    k = MODEL.n_contexts_
    per_step = 16 * k + 24
    with pytest.raises(CapacityError, match=rf"observations=100000 needs .* \({per_step} bytes "
                                            rf"per step for {k} contexts\)"):
        MODEL.predict_proba(walk)


def test_log_likelihood_in_pieces_is_the_whole(monkeypatch) -> None:
    from context_discovery.learning import outputs

    episodes = [WALK[:700], WALK[700:701], WALK[701:1500], WALK[1500:]]
    whole = {g: MODEL.log_likelihood(episodes, given=g) for g in ("predict", -1, None, 0)}
    monkeypatch.setattr(outputs, "_PIECE_STEPS", 7)
    for g, expected in whole.items():
        np.testing.assert_array_equal(MODEL.log_likelihood(episodes, given=g), expected)
        assert expected.shape == (2_000 - 4,)
