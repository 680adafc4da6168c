"""What the peers share: checked episodes, symbols coded against a training
vocabulary, episodes laid out as rows of a matrix, and a forward filter run
on all rows at once (one numpy step per time index for every row).

The filter is that of any hidden Markov model whose step from ``t - 1`` to
``t`` is a matrix ``M_t`` of shape ``(C, C)``: ``alpha_t = alpha_{t-1} M_t``,
normalised; the normaliser is ``P(x_t | x_0 .. x_{t-1})``. For a categorical
HMM ``M_t = A diag(E[:, x_t])`` (one block per symbol); for a cloned HMM
``M_t`` is the block of clone transitions from the clones of ``x_{t-1}`` to
those of ``x_t`` (one block per symbol pair). Rows are padded at their end
with an identity block, which leaves ``alpha`` unchanged and has normaliser 1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from sklearn.exceptions import NotFittedError

from ...errors import SequenceError
from ...learning.counting import Episodes, as_episodes
from ...validation import as_int_array, check_array_range

__all__ = ["Rows", "checked_episodes", "check_episodes", "check_transitions", "check_context",
           "check_fitted", "encode", "as_rows", "with_identity", "forward_filter",
           "predictive_log_likelihood"]


def checked_episodes(episodes: object) -> Episodes:
    """Episodes (a list of 1-D integer arrays, or one array) checked once
    (:func:`~context_discovery.learning.counting.as_episodes`), with at
    least one step: what the peers read, and what they pass on to the
    estimator (which does not check them again).

    Raises
    ------
    InvalidTypeError
        For symbols that are not integers.
    SequenceError
        For negative symbols or no step at all.
    """
    checked = as_episodes(episodes)
    if checked.n_steps == 0:
        raise SequenceError("episodes must hold at least one step, got none")
    return checked


def check_episodes(episodes: object) -> tuple[np.ndarray, np.ndarray]:
    """:func:`checked_episodes` as one int64 array of shape (n,) and the
    bool mask of shape (n,) of episode starts (True at step 0).

    Raises
    ------
    InvalidTypeError, SequenceError
        As :func:`checked_episodes`.
    """
    checked = checked_episodes(episodes)
    # the starts are as_episodes' own array (step 0 a start): not the caller's
    return checked.symbols.astype(np.int64, copy=False), checked.starts


def check_transitions(starts: np.ndarray) -> None:
    """At least one transition: two consecutive steps of one episode.

    Raises
    ------
    SequenceError
        When every episode has a single step.
    """
    if starts.all():
        raise SequenceError(f"episodes must hold at least one transition (an episode of two "
                            f"steps or more), got {starts.size} episode(s) of one step")


def check_context(context: object, n: int, n_contexts: int) -> np.ndarray:
    """Training labels: int64 of shape (n,), in ``[-1, n_contexts)`` (-1:
    no context)."""
    arr = as_int_array(context, "context").astype(np.int64)
    if arr.shape != (n,):
        raise SequenceError(f"context must have one label per step, shape ({n},), got "
                            f"{arr.shape}")
    check_array_range("context", arr, -1, n_contexts - 1)
    return arr


def check_fitted(peer: object, attribute: str) -> None:
    """Raise scikit-learn's ``NotFittedError`` before ``fit``."""
    if not hasattr(peer, attribute):
        raise NotFittedError(f"This {type(peer).__name__} is not fitted yet: call fit() first")


def encode(seq: np.ndarray, vocabulary: np.ndarray) -> np.ndarray:
    """Each symbol's index in the sorted ``vocabulary`` (int64, shape (n,));
    a symbol not in it gets ``len(vocabulary)``, the reserved symbol."""
    index = np.searchsorted(vocabulary, seq)
    found = index < vocabulary.size
    found[found] = vocabulary[index[found]] == seq[found]
    return np.where(found, index, vocabulary.size).astype(np.int64)


@dataclass(frozen=True)
class Rows:
    """Episodes laid out as rows, padded at their end.

    Attributes
    ----------
    codes : ndarray of int64, shape (B, L)
        The coded symbols; ``pad`` after a row's end.
    valid : ndarray of bool, shape (B, L)
        True at real steps. The real steps in row-major order are the
        episodes concatenated.
    """

    codes: np.ndarray
    valid: np.ndarray


def as_rows(codes: np.ndarray, starts: np.ndarray, pad: int,
            row_length: int | None = None) -> Rows:
    """One row per episode (``row_length`` None) or per piece of at most
    ``row_length`` steps of an episode."""
    episode = np.cumsum(starts) - 1
    position = np.arange(codes.shape[0]) - np.flatnonzero(starts)[episode]
    column = position if row_length is None else position % row_length
    row = np.cumsum(column == 0) - 1
    shape = (int(row[-1]) + 1, int(column.max()) + 1)
    out = np.full(shape, pad, dtype=np.int64)
    valid = np.zeros(shape, dtype=bool)
    out[row, column] = codes
    valid[row, column] = True
    return Rows(out, valid)


def with_identity(blocks: np.ndarray) -> np.ndarray:
    """``blocks`` (P, C, C) with an identity block appended (index P, the
    padding block)."""
    c = blocks.shape[1]
    return np.concatenate([blocks, np.eye(c)[None]], axis=0)


def forward_filter(first: np.ndarray, blocks: np.ndarray,
                   ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The normalised forward variables of every row and step.

    Parameters
    ----------
    first : ndarray of float64, shape (B, C)
        The unnormalised ``alpha_0`` of each row.
    blocks : ndarray of float64, shape (P, C, C)
        The step matrices.
    ids : ndarray of int64, shape (B, L)
        ``ids[b, t]``: the block of the step into ``t`` (column 0 unused).

    Returns
    -------
    alphas : ndarray of float32, shape (B, L, C)
        ``alpha_t`` of each row, normalised to sum 1 (float32 to halve the
        memory of a long training walk).
    norms : ndarray of float64, shape (B, L)
        The normalisers: ``P(x_t | x_0 .. x_{t-1})`` (at ``t = 0``, the sum
        of ``first``).
    """
    n_rows, length = ids.shape
    alphas = np.empty((n_rows, length, first.shape[1]), dtype=np.float32)
    norms = np.empty((n_rows, length))
    alpha = first
    for t in range(length):
        if t:
            alpha = np.matmul(alpha[:, None, :], blocks[ids[:, t]])[:, 0]
        norm = alpha.sum(axis=1)
        alpha = alpha / norm[:, None]
        alphas[:, t] = alpha
        norms[:, t] = norm
    return alphas, norms


def predictive_log_likelihood(norms: np.ndarray, valid: np.ndarray) -> float:
    """The sum of ``log P(x_t | x_0 .. x_{t-1})`` over the real steps after
    the first of each row (the first symbol of an episode is not predicted,
    as in :meth:`HierarchicalTransitionModel.log_likelihood`)."""
    predicted = valid.copy()
    predicted[:, 0] = False
    return float(np.log(norms[predicted]).sum())
