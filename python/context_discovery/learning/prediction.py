"""The smoothed next-observation model: ``P(x_{t+1} | x_t)`` (flat) and
``P(x_{t+1} | x_t, u_t)`` (conditioned on the unit ``u_t`` active at ``t`` at
one level), estimated from counts of a training walk.

Smoothing is a hierarchy of Dirichlet priors, each stage backing off to the
one before, so no event has probability zero:

* base: ``P0(x') = (n(x') + 1) / (N + V + 1)``, add-one over the training
  vocabulary of ``V`` observations plus one *unseen* slot that stands for
  every observation not in the vocabulary (``n(x')`` counts ``x'`` as the
  target of the ``N`` training transitions);
* flat: ``P(x'|x) = (n(x, x') + alpha P0(x')) / (n(x) + alpha)``; an unseen
  ``x`` has ``n(x) = 0``, so it predicts ``P0``;
* conditioned: ``P(x'|x, u) = (n(x, u, x') + beta P(x'|x)) / (n(x, u) + beta)``,
  which is the flat model for a unit never seen with ``x``; a step whose unit
  is -1 (no unit yet) uses the flat model.

Only the sparse counts are kept: the ``(x, x')`` pairs seen in training with
their counts, and per level the ``(x, x', u)`` triples (``u >= 0``) with theirs.
Transitions across an episode boundary are neither counted nor predicted.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Iterator, Mapping

import numpy as np
import scipy.sparse as sp

from ..errors import FileFormatError, InvalidParameterError
from ..files import npz_array, npz_int
from ..memory import check_memory
from ..validation import as_bool_array, as_int_array
from . import chunks, counting
from .counting import Episodes, _episodes, _node_occurrences, _pair_unit_counts, _transitions

__all__ = ["NextObservationModel"]

#: Code spaces up to this size are counted and looked up with dense tables.
_DENSE_LIMIT = 50_000_000

#: Rows of a full distribution built at once (bounds the temporaries).
_CHUNK = 65_536


def _distinct(values: np.ndarray) -> np.ndarray:
    """The distinct non-negative ``values``, sorted (int64)."""
    if values.size and values.max() < _DENSE_LIMIT:
        return np.flatnonzero(np.bincount(values)).astype(np.int64)
    return np.unique(values).astype(np.int64)


def _index(sorted_keys: np.ndarray, keys: np.ndarray) -> np.ndarray:
    """Position of each key in ``sorted_keys``, -1 where it is absent; a
    dense table when the keys are small (O(n) instead of O(n log m))."""
    if len(sorted_keys) == 0:
        return np.full(keys.shape, -1, dtype=np.int64)
    top = int(sorted_keys[-1]) + 1
    if top <= _DENSE_LIMIT and keys.size > top // 8:
        table = np.full(top + 1, -1, dtype=np.int64)  # the last slot: any absent key
        table[sorted_keys] = np.arange(len(sorted_keys))
        return table[np.where((keys >= 0) & (keys < top), keys, top)]
    pos = np.minimum(np.searchsorted(sorted_keys, keys), len(sorted_keys) - 1)
    return np.where(sorted_keys[pos] == keys, pos, -1)


def _counts_of(sorted_keys: np.ndarray, counts: np.ndarray, keys: np.ndarray) -> np.ndarray:
    """The count of each key (0 where absent), as float64."""
    pos = _index(sorted_keys, keys)
    found = np.append(counts, 0)[pos]  # pos -1 reads the appended 0
    return found.astype(np.float64)


def _checked_pieces(pieces: Iterable[tuple[object, object]]
                    ) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """The pieces of :meth:`NextObservationModel.fit_chunks`, each checked."""
    n_levels: int | None = None
    for i, (observations, units) in enumerate(pieces):
        x = NextObservationModel._symbols(observations, f"observations of piece {i}")
        u = as_int_array(units, f"units of piece {i}", 2)
        n_levels = u.shape[0] if n_levels is None else n_levels
        if u.shape != (n_levels, x.shape[0]):
            raise InvalidParameterError(f"units of piece {i} must have shape ({n_levels}, "
                                        f"{x.shape[0]}), got {u.shape}")
        if u.size and u.min() < -1:
            raise InvalidParameterError(f"units of piece {i} must be units >= -1 (-1 = no "
                                        f"unit), got {u.min()}")
        yield x, u


def _unit_row(units: object, name: str, n: int) -> np.ndarray:
    """The units of ``n`` steps, checked; integers of any dtype (not copied)."""
    row = as_int_array(units, name)
    if row.shape != (n,):
        raise InvalidParameterError(f"{name} must have shape ({n},) like the observations, "
                                    f"got {row.shape}")
    if n and row.min() < -1:
        raise InvalidParameterError(f"{name} must be units >= -1 (-1 = no unit), got "
                                    f"{row.min()}")
    return row


class NextObservationModel:
    """The smoothed next-observation model of the module docstring.

    Parameters
    ----------
    alpha, beta : float, default 1.0
        Prior strengths (pseudo-counts) of the flat and the conditioned stage.

    Attributes
    ----------
    vocabulary_ : ndarray of int64, shape (V,)
        The distinct training observations, sorted. Column ``j < V`` of
        :meth:`proba` is the observation ``vocabulary_[j]``; column ``V`` is
        every observation outside the vocabulary.
    n_levels_ : int
        Unit sequences the conditioned stage was fitted on.
    n_transitions_ : int
        Training transitions ``N`` (within episodes).
    """

    def __init__(self, alpha: float = 1.0, beta: float = 1.0) -> None:
        for name, value in (("alpha", alpha), ("beta", beta)):
            if not value > 0:
                raise InvalidParameterError(f"{name} must be positive, got {value!r}")
        self.alpha = alpha
        self.beta = beta

    # ------------------------------------------------------------------ fit
    def fit(self, observations: object, units: Iterable[object] = (), *,
            starts: object = None) -> NextObservationModel:
        """Count the training walk.

        Parameters
        ----------
        observations : array_like of int, shape (n,)
            Non-negative symbols.
        units : iterable of array_like of int, shape (n,) each, optional
            The active unit at each step (-1 = none), one array per level:
            a ``(n_levels, n)`` array or a generator (one level in memory at a
            time). Empty: the flat model only.
        starts : array_like of bool, shape (n,), optional
            True at the first step of each episode.

        Returns
        -------
        self
        """
        x = self._symbols(observations, "observations")
        if x.shape[0] < 2:
            raise InvalidParameterError(f"need at least two training steps, got {x.shape[0]}")
        self._inside(starts, x.shape[0])  # checks the mask
        mask = None if starts is None else np.ascontiguousarray(starts, dtype=bool)
        return self._fit(_episodes(x, mask, owned=False), units, check=True)

    def _fit(self, episodes: Episodes, units: Iterable[object] = (),
             check: bool = False) -> NextObservationModel:
        """:meth:`fit`'s kernel, for checked episodes of at least two steps
        (the estimator's training walk): nothing checked again but, with
        ``check``, each row of ``units`` as it is read (and its number of
        units, by the public :func:`~context_discovery.learning.counting.pair_unit_counts`)."""
        x = episodes.symbols.astype(np.int64, copy=False)
        # the pairs within episodes and the pair of each step (-1 across an
        # episode boundary), in one pass in the core
        pair_of_step, pairs = _transitions(episodes)
        self._set_pairs(_distinct(x), pairs, _node_occurrences(pair_of_step, len(pairs)))
        self.level_units_: list[int] = []
        self.level_keys_: list[np.ndarray] = []
        self.level_counts_: list[np.ndarray] = []
        count = counting.pair_unit_counts if check else _pair_unit_counts
        for li, row in enumerate(units):
            u = (_unit_row(row, f"units[{li}]", x.shape[0]) if check
                 else np.asarray(row))[:-1]
            n_units = int(u.max()) + 1 if u.size else 0
            keys, counts = count(pair_of_step, np.ascontiguousarray(u), len(self.pair_keys_),
                                 n_units)
            self.level_units_.append(n_units)
            self.level_keys_.append(keys)
            self.level_counts_.append(counts)
        self._derive()
        return self

    def _set_pairs(self, vocabulary: np.ndarray, pairs: np.ndarray,
                   pair_counts: np.ndarray) -> None:
        """The vocabulary and the sorted pair table with its counts; pairs come
        sorted, and so do their keys (the vocabulary is sorted)."""
        self.vocabulary_ = vocabulary
        v1 = len(vocabulary) + 1
        codes = self._encode(pairs.reshape(-1)).reshape(-1, 2)
        self.pair_keys_ = codes[:, 0] * v1 + codes[:, 1]
        self.pair_counts_ = pair_counts.astype(np.int64)

    def fit_chunks(self, pieces: Iterable[tuple[object, object]]) -> NextObservationModel:
        """:meth:`fit` of one walk given in consecutive pieces, never joined.

        Parameters
        ----------
        pieces : iterable of (observations, units)
            In walk order: a piece's observations (array_like of int, shape
            (n_i,)) and the units active at its steps (array_like of int,
            shape (n_levels, n_i), the same ``n_levels`` for every piece; 0
            rows for the flat model only). The step from a piece's last
            observation to the next piece's first is counted as any other.

        Returns
        -------
        self
            With counts identical to :meth:`fit` of the concatenated
            observations and units (without ``starts``).
        """
        checked = _checked_pieces(pieces)
        first = next(checked, None)
        n_levels = 0 if first is None else first[1].shape[0]
        counts = chunks.piece_counts(itertools.chain([] if first is None else [first], checked),
                                     n_levels)
        if counts.n < 2:
            raise InvalidParameterError(f"need at least two training steps, got {counts.n}")
        # a walk of two or more steps has every observation in a pair
        self._set_pairs(_distinct(counts.pairs.reshape(-1)), counts.pairs, counts.pair_counts)
        pair_keys = chunks.symbol_pair_keys(counts.pairs)
        self.level_units_, self.level_keys_, self.level_counts_ = [], [], []
        for (triples, triple_counts), highest in zip(counts.triples, counts.highest,
                                                     strict=True):
            pair = np.searchsorted(pair_keys, chunks.symbol_pair_keys(triples[:, :2]))
            self.level_units_.append(highest + 1)
            self.level_keys_.append(pair * (highest + 1) + triples[:, 2])
            self.level_counts_.append(triple_counts)
        self._derive()
        return self

    def _derive(self) -> None:
        """The marginal counts and the base distribution, from the sparse counts."""
        v1 = len(self.vocabulary_) + 1
        src, dst = self.pair_keys_ // v1, self.pair_keys_ % v1
        weights = self.pair_counts_.astype(np.float64)
        self._n_source = np.bincount(src, weights, minlength=v1)
        n_next = np.bincount(dst, weights, minlength=v1)
        self._p0 = (n_next + 1.0) / (n_next.sum() + v1)
        self._flat_matrix = sp.csr_array((weights, (src, dst)), shape=(v1, v1))
        self.n_levels_ = len(self.level_keys_)
        self.n_transitions_ = int(self.pair_counts_.sum())
        self._context_keys: list[np.ndarray] = []
        self._context_counts: list[np.ndarray] = []
        self._cond_matrices: list[sp.csr_array] = []
        for n_units, keys, counts in zip(self.level_units_, self.level_keys_,
                                         self.level_counts_, strict=True):
            pair, unit = keys // max(n_units, 1), keys % max(n_units, 1)
            context = src[pair] * n_units + unit  # the key of (x, u)
            ctx_keys, row = np.unique(context, return_inverse=True)
            self._context_keys.append(ctx_keys)
            self._context_counts.append(np.bincount(row, counts, minlength=len(ctx_keys)))
            # one extra all-zero row for an (x, u) never seen in training
            self._cond_matrices.append(sp.csr_array(
                (counts.astype(np.float64), (row, dst[pair])), shape=(len(ctx_keys) + 1, v1)))

    # ----------------------------------------------------------- inputs
    @staticmethod
    def _symbols(observations: object, name: str) -> np.ndarray:
        x = as_int_array(observations, name).astype(np.int64, copy=False)
        if x.size and x.min() < 0:
            raise InvalidParameterError(f"{name} must be non-negative integers, got {x.min()}")
        return x

    @staticmethod
    def _inside(starts: object, n: int) -> np.ndarray:
        """Which transitions ``t -> t+1`` stay inside an episode: shape (n - 1,)."""
        if starts is None:
            return np.ones(max(n - 1, 0), dtype=bool)
        s = as_bool_array(starts, "starts", 1)
        if s.shape != (n,):
            raise InvalidParameterError(f"starts must have shape ({n},), got {s.shape}")
        return ~s[1:]

    def _encode(self, symbols: np.ndarray) -> np.ndarray:
        """Column of each symbol: its index in ``vocabulary_``, ``V`` if absent."""
        vocab = self.vocabulary_
        pos = _index(vocab, symbols)
        return np.where(pos >= 0, pos, len(vocab))

    def _check_fitted(self) -> None:
        if not hasattr(self, "vocabulary_"):
            raise InvalidParameterError("this NextObservationModel is not fitted: call fit()")

    def _check_level(self, level: int) -> None:
        if not 0 <= level < self.n_levels_:
            raise InvalidParameterError(f"level must be in [0, {self.n_levels_ - 1}], got "
                                        f"{level}")

    def _checked_steps(self, observations: object, units: object, level: int | None,
                       starts: object) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """The arguments of :meth:`proba_of` and :meth:`proba`, checked: the
        symbols (int64), which transitions stay inside an episode, and the
        units at ``level`` (None for the flat model)."""
        self._check_fitted()
        x = self._symbols(observations, "observations")
        inside = self._inside(starts, x.shape[0])
        if level is None:
            return x, inside, None
        self._check_level(level)
        if units is None:
            raise InvalidParameterError(f"units are needed to predict at level {level}")
        return x, inside, _unit_row(units, "units", x.shape[0])

    def _steps(self, x: np.ndarray, inside: np.ndarray, units: np.ndarray | None,
               level: int | None) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """Source and target columns of the predicted steps (those ``inside``
        an episode), and their units (None for the flat model), from checked
        arguments (``x`` of any integer dtype)."""
        codes = self._encode(x.astype(np.int64, copy=False))
        a, b = codes[:-1][inside], codes[1:][inside]
        if units is None or level is None:
            return a, b, None
        return a, b, units[:-1][inside].astype(np.int64)

    # ------------------------------------------------------- prediction
    def _flat_of(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        v1 = len(self.vocabulary_) + 1
        n_ab = _counts_of(self.pair_keys_, self.pair_counts_, a * v1 + b)
        return (n_ab + self.alpha * self._p0[b]) / (self._n_source[a] + self.alpha)

    def _conditioned_of(self, a: np.ndarray, b: np.ndarray, u: np.ndarray, level: int,
                        p_flat: np.ndarray) -> np.ndarray:
        v1, n_units = len(self.vocabulary_) + 1, self.level_units_[level]
        known = (u >= 0) & (u < n_units)
        pair = _index(self.pair_keys_, a * v1 + b)
        triple = np.where(known & (pair >= 0), pair * n_units + u, -1)
        n_aub = _counts_of(self.level_keys_[level], self.level_counts_[level], triple)
        n_au = _counts_of(self._context_keys[level], self._context_counts[level],
                          np.where(known, a * n_units + u, -1))
        p_cond = (n_aub + self.beta * p_flat) / (n_au + self.beta)
        return np.where(u >= 0, p_cond, p_flat)

    def proba_of(self, observations: object, units: object = None, *, level: int | None = None,
                 starts: object = None) -> np.ndarray:
        """The probability of each observed next observation.

        Parameters
        ----------
        observations : array_like of int, shape (n,)
            A (test) walk; observations outside ``vocabulary_`` are fine.
        units : array_like of int, shape (n,), optional
            The active unit at each step at ``level`` (-1 = none); needed when
            ``level`` is given.
        level : int or None, default None
            The fitted level to condition on; None: the flat model.
        starts : array_like of bool, shape (n,), optional
            True at the first step of each episode.

        Returns
        -------
        ndarray of float64, shape (n_predicted,)
            ``P(x_{t+1} | x_t[, u_t])`` for every step ``t`` whose successor is
            in the same episode (``n - 1`` steps without ``starts``), in order.
        """
        return self._proba_of(*self._checked_steps(observations, units, level, starts), level)

    def _proba_of(self, x: np.ndarray, inside: np.ndarray, units: np.ndarray | None,
                  level: int | None) -> np.ndarray:
        """:meth:`proba_of`'s kernel: checked symbols ``x`` (any integer
        dtype, shape (n,)), which transitions stay inside an episode (shape
        (n - 1,)), the units at ``level`` (shape (n,); None for the flat
        model); nothing is checked again."""
        a, b, u = self._steps(x, inside, units, level)
        p_flat = self._flat_of(a, b)
        if u is None or level is None:
            return p_flat
        return self._conditioned_of(a, b, u, level, p_flat)

    def proba_of_levels(self, observations: object, units: object, *,
                        starts: object = None) -> np.ndarray:
        """:meth:`proba_of` for the flat model and every level at once.

        ``units`` is ``(n_levels_, n)``; returns float64 of shape
        ``(1 + n_levels_, n_predicted)``: row 0 flat, row ``l + 1``
        conditioned on level ``l``."""
        x, inside, _ = self._checked_steps(observations, None, None, starts)
        (a, b, _), n = self._steps(x, inside, None, None), x.shape[0]
        rows = as_int_array(units, "units", 2)
        if rows.shape[0] != self.n_levels_:
            raise InvalidParameterError(f"units must have {self.n_levels_} rows (one per "
                                        f"level), got {rows.shape[0]}")
        p_flat = self._flat_of(a, b)
        out = [p_flat]
        for li in range(self.n_levels_):
            u = _unit_row(rows[li], f"units[{li}]", n)[:-1][inside].astype(np.int64)
            out.append(self._conditioned_of(a, b, u, li, p_flat))
        return np.vstack(out)

    def proba(self, observations: object, units: object = None, *, level: int | None = None,
              starts: object = None) -> np.ndarray:
        """The full next-observation distribution at each predicted step.

        Parameters as in :meth:`proba_of`.

        Returns
        -------
        ndarray of float64, shape (n_predicted, V + 1)
            Row ``i`` is the distribution of the ``i``-th predicted step's next
            observation: column ``j < V`` the observation ``vocabulary_[j]``,
            column ``V`` any observation outside the vocabulary. Rows sum to
            one; ``proba(...)[i, column of x_{t+1}] == proba_of(...)[i]``.
            Memory: ``8 (V + 1)`` bytes per step (800 MB for 1M steps and 100
            observations); :meth:`proba_of` never builds the matrix.
        """
        return self._proba(*self._checked_steps(observations, units, level, starts), level)

    def _proba(self, x: np.ndarray, inside: np.ndarray, units: np.ndarray | None,
               level: int | None) -> np.ndarray:
        """:meth:`proba`'s kernel, for checked arguments (as
        :meth:`_proba_of`); the memory is still checked."""
        a, b, u = self._steps(x, inside, units, level)
        v1 = len(self.vocabulary_) + 1
        check_memory("observations", a.shape[0], 8 * v1 * a.shape[0], f"{8 * v1} bytes per step")
        out = np.empty((a.shape[0], v1), dtype=np.float64)
        for lo in range(0, a.shape[0], _CHUNK):
            rows = slice(lo, lo + _CHUNK)
            ar = a[rows]
            flat = ((self._flat_matrix[ar].toarray() + self.alpha * self._p0)
                    / (self._n_source[ar] + self.alpha)[:, None])
            if u is None or level is None:
                out[rows] = flat
                continue
            out[rows] = self._conditioned_rows(ar, u[rows], level, flat)
        return out

    def _conditioned_rows(self, a: np.ndarray, u: np.ndarray, level: int,
                          flat: np.ndarray) -> np.ndarray:
        n_units, keys = self.level_units_[level], self._context_keys[level]
        known = (u >= 0) & (u < n_units)
        row = _index(keys, np.where(known, a * n_units + u, -1))
        row = np.where(row >= 0, row, len(keys))  # the all-zero row
        n_au = np.append(self._context_counts[level], 0.0)[row]
        cond = ((self._cond_matrices[level][row].toarray() + self.beta * flat)
                / (n_au + self.beta)[:, None])
        return np.where((u >= 0)[:, None], cond, flat)

    # ------------------------------------------------------ persistence
    def to_arrays(self) -> dict[str, np.ndarray]:
        """The fitted counts as plain arrays (see :meth:`from_arrays`)."""
        self._check_fitted()
        out = {"alpha": np.array(float(self.alpha)), "beta": np.array(float(self.beta)),
               "vocabulary": self.vocabulary_, "pair_keys": self.pair_keys_,
               "pair_counts": self.pair_counts_, "n_levels": np.array(self.n_levels_)}
        for li in range(self.n_levels_):
            out[f"level{li}/n_units"] = np.array(self.level_units_[li], dtype=np.int64)
            out[f"level{li}/keys"] = self.level_keys_[li]
            out[f"level{li}/counts"] = self.level_counts_[li]
        return out

    @classmethod
    def from_arrays(cls, arrays: Mapping[str, np.ndarray], where: str) -> NextObservationModel:
        """Inverse of :meth:`to_arrays`; every array is checked.

        Raises
        ------
        FileFormatError
            For a missing, mistyped or inconsistent array (``where`` names it).
        """
        alpha = float(npz_array(arrays, "alpha", where, "f", ()))
        beta = float(npz_array(arrays, "beta", where, "f", ()))
        if not (alpha > 0 and beta > 0):
            raise FileFormatError(f"{where}: alpha and beta must be positive")
        model = cls(alpha, beta)
        vocab = npz_array(arrays, "vocabulary", where, "iu", (None,)).astype(np.int64)
        if vocab.size == 0 or vocab[0] < 0 or np.any(np.diff(vocab) <= 0):
            raise FileFormatError(f"{where}: vocabulary must be non-empty, non-negative and "
                                  f"strictly increasing")
        v1 = len(vocab) + 1
        model.vocabulary_ = vocab
        model.pair_keys_, model.pair_counts_ = _checked_counts(
            arrays, "pair_keys", "pair_counts", where, (v1 - 1) * v1)
        n_levels = npz_int(arrays, "n_levels", where, 0)
        model.level_units_, model.level_keys_, model.level_counts_ = [], [], []
        for li in range(n_levels):
            n_units = npz_int(arrays, f"level{li}/n_units", where, 0)
            keys, counts = _checked_counts(arrays, f"level{li}/keys", f"level{li}/counts",
                                           where, len(model.pair_keys_) * n_units)
            if counts.sum() > model.pair_counts_.sum():
                raise FileFormatError(f"{where}: level {li} counts more transitions than the "
                                      f"flat model")
            model.level_units_.append(n_units)
            model.level_keys_.append(keys)
            model.level_counts_.append(counts)
        model._derive()
        return model


def _checked_counts(arrays: Mapping[str, np.ndarray], keys_name: str, counts_name: str,
                    where: str, top: int) -> tuple[np.ndarray, np.ndarray]:
    """Sparse counts: strictly increasing keys in ``[0, top)``, counts >= 1."""
    keys = npz_array(arrays, keys_name, where, "iu", (None,)).astype(np.int64)
    counts = npz_array(arrays, counts_name, where, "iu", keys.shape).astype(np.int64)
    if keys.size and (keys[0] < 0 or keys[-1] >= top or np.any(np.diff(keys) <= 0)):
        raise FileFormatError(f"{where}: {keys_name} must be strictly increasing in [0, {top})")
    if counts.size and counts.min() < 1:
        raise FileFormatError(f"{where}: {counts_name} must be >= 1")
    return keys, counts
