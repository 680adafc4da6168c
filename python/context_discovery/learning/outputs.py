"""The estimator's outputs, in the conventions of scikit-learn's mixtures
and hmmlearn:

* ``transform(obs)``: the unit active at every level and step;
* ``predict(obs)``: the context of every step from the causal filter (-1
  before the layer's first event in the episode); without a context layer
  (``n_contexts=None``, ``paper()``) the top level's units;
* ``predict_proba(obs)``: the filtered context posteriors
  ``P(context_t | x_0 .. x_t)``, shape ``(n, n_contexts)``;
* ``predict_next_proba(obs, given=...)``, ``log_likelihood(obs, given=...)``
  and ``score(obs, given=...)``: the next observation's distribution, its
  log-probability and their mean, conditioned on what ``given`` names (the
  output of ``predict`` by default, a level's units, or nothing).

:class:`OutputsMixin` holds them for
:class:`~context_discovery.learning.hierarchy.HierarchicalTransitionModel`,
which gives it the units of its levels and its context layer
(``_rows``) and the next-observation counts of its training walk
(``next_observation_model_``).

Unseen data. ``transform`` maps transitions to the fitted node tables. A
transition never seen in ``fit`` (including any transition into or out of an
unseen observation) emits no event: it is dropped from the level's sequence,
so the active unit stays the last known one, and the levels above treat the
drop as a break (no transition is formed across it, as across an episode
boundary), so a novel stretch never produces a wrong node id.

Prediction. ``predict_next_proba``, ``log_likelihood`` and ``score`` predict
the next observation from the current one and what their ``given`` argument
names (the output of ``predict`` by default, a level's units, or nothing; an
argument of the method, so ``get_params()`` is unchanged), with the smoothed
counts of :class:`~context_discovery.learning.prediction.NextObservationModel`.
``fit`` takes those counts once, from the units of every level and the
contexts over the training walk, and keeps only the sparse counts (about 1 MB for a
default fit on 10M rooms-world steps; about 1.4 s more fitting time there); the
training walk itself is not kept. They are saved with the model.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from typing import Any, Literal, overload

import numpy as np

from ..errors import InvalidParameterError, InvalidTypeError
from ..memory import check_memory
from ..validation import check_int_tuple, is_integer
from .chunks import Chunks
from .contexts import ContextLayer
from .contexts.layer import POSTERIOR_BYTES_PER_STEP_AND_CONTEXT
from .counting import Episodes, as_episodes
from .levels import Level
from .prediction import NextObservationModel
from .tracking import ContextTracker

__all__ = ["OutputsMixin", "PREDICTION_BYTES_PER_STEP"]

#: What the next-observation methods condition on: ``"predict"`` (the
#: output of ``predict``: the context, or the top level's unit without a
#: context layer), ``"context"`` (the context layer's context; an error
#: without one), a level (an int, negative from the top) or None (nothing:
#: the flat ``P(x_{t+1} | x_t)``).
Given = int | Literal["predict", "context"] | None

#: Steps :meth:`OutputsMixin.log_likelihood` predicts at once.
_PIECE_STEPS = 1 << 20

#: Bytes of the look-ups per step of a piece (about 90 measured, so a
#: piece takes about 100 MB).
_PIECE_BYTES_PER_STEP = 96

#: Bytes a step of :meth:`OutputsMixin.log_likelihood` (and ``score``)
#: keeps besides its pieces: the int64 symbols and the episode starts (a
#: copy unless given as int64), the units conditioned on, the context
#: filter's run and the float64 result (19 measured on 8M steps of uint16
#: symbols, given the context).
PREDICTION_BYTES_PER_STEP = 24


class OutputsMixin:
    """``predict``, ``predict_proba``, ``predict_next_proba``,
    ``log_likelihood`` and ``score`` of the module docstring, for an
    estimator with fitted levels (``n_levels_``), an optional context layer
    (``context_layer_``), the next-observation counts of its training walk
    per row of ``_rows`` (``next_observation_model_``) and
    ``_units(episodes, chosen)``: the units of the chosen levels in one
    native pass.

    Each public method checks its observations once
    (:func:`~context_discovery.learning.counting.as_episodes`) and passes
    the :class:`~context_discovery.learning.counting.Episodes` down to
    kernels that do not check them again."""

    fit: Callable[..., OutputsMixin]  # the host estimator's
    levels_: list[Level]
    n_levels_: int
    collapse_repeats: bool
    context_layer_: ContextLayer | None
    next_observation_model_: NextObservationModel

    def _check_fitted(self) -> None:  # the host estimator's
        raise NotImplementedError

    def fit_transform(
        self, observations: np.ndarray | Sequence[np.ndarray], y: None = None, **fit_params: Any
    ) -> np.ndarray:
        """``fit(observations).transform(observations)``, the observations
        checked once."""
        walk = _walk(observations)
        return self.fit(walk, **fit_params).transform(walk)  # type: ignore[return-value]

    def fit_predict(
        self, observations: np.ndarray | Sequence[np.ndarray], y: None = None, **fit_params: Any
    ) -> np.ndarray:
        """``fit(observations).predict(observations)``: the context of every
        training step, the observations checked once."""
        walk = _walk(observations)
        return self.fit(walk, **fit_params).predict(walk)  # type: ignore[return-value]

    def _units(self, episodes: Episodes, chosen: list[int]) -> np.ndarray:  # the host's
        raise NotImplementedError

    # ----------------------------------------------------------- the levels
    @overload
    def transform(self, observations: Chunks,
                  levels: Sequence[int] | None = None) -> list[np.ndarray]: ...

    @overload
    def transform(self, observations: np.ndarray | Sequence[np.ndarray] | Episodes,
                  levels: Sequence[int] | None = None) -> np.ndarray: ...

    def transform(
        self,
        observations: np.ndarray | Sequence[np.ndarray] | Episodes | Chunks,
        levels: Sequence[int] | None = None,
    ) -> np.ndarray | list[np.ndarray]:
        """The unit active at every level and step.

        Parameters
        ----------
        observations : array_like of int, shape (n,), list of episodes, Episodes or Chunks
            Any sequence of non-negative integers; transitions never seen in
            ``fit`` emit no event (the unit stays the last known one). A 1-D
            integer array is read in place, in its own dtype (no copy).
            Checked once, by
            :func:`~context_discovery.learning.counting.as_episodes` (as the
            observations of every other output).
            :class:`~context_discovery.learning.chunks.Chunks` are one
            sequence, read one chunk at a time.
        levels : sequence of int, optional
            The levels to return, in this order (negative values count from
            the top: ``[-1]`` is the top level only); default all. Only the
            levels up to the highest one asked for are computed. The
            contexts are :meth:`predict`'s.

        Returns
        -------
        units : ndarray of shape (len(levels), n)
            ``units[i, t]``: the unit of level ``levels[i]``'s latest node
            known at or before step ``t`` (episodes concatenated), -1 before
            the level's first node in the step's episode. The dtype is the
            smallest signed integer type that holds every unit of the model
            and -1: ``int8`` for at most 128 units per level (the defaults),
            so a 10M-step walk of 9 levels takes 90 MB.
        units : list of ndarray of shape (len(levels), n_i), for Chunks
            One array per chunk (empty chunks included), in order, in the same
            dtype: ``np.concatenate(units, axis=1)`` is bit for bit the
            transform of the concatenated chunks. They are all kept, so ask for
            the levels needed (``levels=[-1]``: 1 byte per step with the
            defaults), or feed the chunks to :meth:`tracker` to handle each
            chunk's units as they come.

        Notes
        -----
        One pass over the observations in the Rust core, all levels at once,
        with the interpreter released (Ctrl-C works between chunks).
        """
        self._check_fitted()
        n = self.n_levels_
        chosen = [c % n for c in (range(n) if levels is None
                                  else check_int_tuple("levels", levels, low=-n, high=n - 1))]
        if isinstance(observations, Chunks):
            return list(self._chunk_rows(observations, chosen))
        return self._rows(as_episodes(observations), chosen)

    def tracker(self) -> ContextTracker:
        """A :class:`~context_discovery.learning.tracking.ContextTracker`: the
        units of :meth:`transform` and the contexts of :meth:`predict`, one
        observation or chunk at a time."""
        self._check_fitted()
        return ContextTracker(self.levels_, bool(self.collapse_repeats), self.context_layer_)

    # ---------------------------------------------------------------- rows
    @property
    def _n_rows(self) -> int:
        """The rows of :meth:`_rows`: the levels, and the contexts with a
        context layer (the rows the next-observation counts are kept for)."""
        return self.n_levels_ + (self.context_layer_ is not None)

    def _rows(self, episodes: Episodes, chosen: list[int]) -> np.ndarray:
        """The units of the chosen rows for checked episodes (not checked
        again), in one pass: the levels' (:meth:`transform`), and as row
        ``n_levels_`` the contexts (:meth:`predict`)."""
        layer = self.context_layer_
        if layer is None or self.n_levels_ not in chosen:
            return self._units(episodes, chosen)
        below = [c for c in chosen if c != self.n_levels_]
        units = self._units(episodes, [*below, layer.level])
        out = np.empty((len(chosen), episodes.n_steps), dtype=units.dtype)
        contexts = layer.labels(units[-1], episodes.starts, dtype=units.dtype)
        rows = iter(units[:-1])
        for i, c in enumerate(chosen):
            out[i] = contexts if c == self.n_levels_ else next(rows)
        return out

    def _chunk_rows(self, chunks: Chunks, chosen: list[int]) -> Iterator[np.ndarray]:
        """:meth:`_rows` of chunks: one array of the chosen rows per chunk,
        made as each chunk is read (a pass over the walk holds one chunk's
        rows, not the walk's), by a tracker (with the context layer only when
        its row is asked for)."""
        layer = self.context_layer_ if self.n_levels_ in chosen else None
        tracker = ContextTracker(self.levels_, bool(self.collapse_repeats), layer)
        # the chunks are checked as they are read: the tracker's kernel takes them
        for chunk in chunks:
            units, contexts = tracker._update(chunk)
            if contexts is None:
                yield units[chosen]
            else:
                yield np.concatenate([units, contexts[None]])[chosen]


    # ------------------------------------------------------------ contexts
    @property
    def _predicted_row(self) -> int:
        """The row of ``_rows`` that ``predict`` gives: the context layer's,
        or the top level's without one."""
        return self.n_levels_ if self.context_layer_ is not None else self.n_levels_ - 1

    def _layer(self, what: str) -> ContextLayer:
        """The context layer, or the error of ``what`` without one."""
        if self.context_layer_ is None:
            raise InvalidParameterError(
                f"{what} needs a context layer, and this model has none (n_contexts=None, "
                f"the paper's model): predict gives its top level's units")
        return self.context_layer_

    @overload
    def predict(self, observations: Chunks) -> list[np.ndarray]: ...

    @overload
    def predict(self, observations: np.ndarray | Sequence[np.ndarray] | Episodes
                ) -> np.ndarray: ...

    def predict(self, observations: np.ndarray | Sequence[np.ndarray] | Episodes | Chunks
                ) -> np.ndarray | list[np.ndarray]:
        """The context of every step, from the causal filter.

        Parameters
        ----------
        observations : array_like of int, shape (n,), list of episodes, or Chunks
            As for ``transform``.

        Returns
        -------
        contexts : ndarray of shape (n,)
            ``contexts[t]``: the most probable context given the context
            layer's events up to step ``t`` (the unit changes of its level,
            ``context_layer_.level``; ties: the smallest context), -1 before
            the level's first event in the step's episode. Without a context
            layer (``n_contexts=None``, ``paper()``): the top level's unit,
            ``transform(observations, levels=[-1])[0]``. In ``transform``'s
            dtype (``int8`` with the defaults).
        contexts : list of ndarray of shape (n_i,), for Chunks
            One array per chunk, in order: their concatenation is the
            prediction of the concatenated chunks.
        """
        self._check_fitted()
        row = self._predicted_row
        if isinstance(observations, Chunks):
            return [rows[0] for rows in self._chunk_rows(observations, [row])]
        return self._rows(as_episodes(observations), [row])[0]

    def predict_proba(self, observations: np.ndarray | Sequence[np.ndarray] | Episodes | Chunks
                      ) -> np.ndarray:
        """The filtered context posteriors ``P(context_t | x_0 .. x_t)``.

        Parameters
        ----------
        observations : array_like of int, shape (n,), list of episodes, or Chunks
            As for ``transform`` (Chunks are joined: one array).

        Returns
        -------
        ndarray of float64, shape (n, ``n_contexts_``)
            Row ``t``: the context layer's posterior after the latest event
            of its level at or before step ``t`` in the step's episode, the
            distribution whose most probable context (the first on a tie) is
            ``predict(observations)[t]``. Before the episode's first event
            (where ``predict`` gives -1) the row is the layer's start
            distribution ``context_layer_.start``: the prior, no evidence
            having been seen. Rows sum to one. Memory:
            ``16 n_contexts_ + 24`` bytes per step, checked before anything
            is computed.

        Raises
        ------
        InvalidParameterError
            When the model has no context layer (``n_contexts=None``): there
            are no contexts to give probabilities of.
        CapacityError
            When the posteriors do not fit in the available memory.
        """
        self._check_fitted()
        layer = self._layer("predict_proba")
        episodes = as_episodes(observations)
        n, k = episodes.n_steps, layer.n_contexts
        per_step = POSTERIOR_BYTES_PER_STEP_AND_CONTEXT * k + PREDICTION_BYTES_PER_STEP
        check_memory("observations", n, n * per_step,
                     f"{per_step} bytes per step for {k} contexts")
        units = self._rows(episodes, [layer.level])[0]
        return layer.posteriors(units, episodes.starts)

    # -------------------------------------------------- next observation
    def _given_row(self, given: Given) -> int | None:
        """The row of ``_rows`` (and of the next-observation model) that
        ``given`` names; None for the flat model."""
        if given is None:
            return None
        if isinstance(given, str):
            if given == "predict":
                return self._predicted_row
            if given == "context":
                self._layer("given='context'")
                return self.n_levels_
            raise InvalidParameterError(f"given must be 'predict', 'context', a level or "
                                        f"None, got {given!r}")
        n = self.n_levels_
        if not is_integer(given):
            raise InvalidTypeError(f"given must be 'predict', 'context', a level or "
                                        f"None, got {type(given).__name__} {given!r}")
        if not -n <= int(given) < n:
            raise InvalidParameterError(f"given must be a level in [{-n}, {n - 1}] (or "
                                        f"'predict', 'context', None), got {int(given)}")
        return int(given) % n

    def _prediction_input(
        self, observations: np.ndarray | Sequence[np.ndarray] | Episodes, given: Given
    ) -> tuple[Episodes, np.ndarray | None, int | None]:
        """The checked episodes, the units ``given`` names (None for the
        flat model) and their row."""
        self._check_fitted()
        row = self._given_row(given)
        seq = as_episodes(observations)
        n = seq.n_steps
        # before the units and the predictions are made (as transform's
        # native tables are checked before they are allocated)
        check_memory("observations", n, n * PREDICTION_BYTES_PER_STEP
                     + min(n, _PIECE_STEPS) * _PIECE_BYTES_PER_STEP,
                     f"{PREDICTION_BYTES_PER_STEP} bytes per step to predict, plus "
                     f"{_PIECE_BYTES_PER_STEP} per step of the first {_PIECE_STEPS:,}")
        if row is None:
            return seq, None, None
        return seq, self._rows(seq, [row])[0], row

    def predict_next_proba(self, observations: np.ndarray | Sequence[np.ndarray] | Episodes,
                           given: Given = "predict") -> np.ndarray:
        """The next observation's distribution at each step.

        Row ``i`` predicts ``x_{t+1}`` from ``x_0 .. x_t`` (causal): from
        ``x_t`` and, at step ``t``, what ``given`` names, with the smoothing
        and back-off of :mod:`context_discovery.learning.prediction`: a unit
        (or context) never seen with ``x_t`` in training, or none yet (-1),
        backs off to the flat ``P(x_{t+1} | x_t)``, an observation ``x_t``
        never seen in training to the add-one base distribution. The counts
        are those of the training walk, taken at fit time.

        Parameters
        ----------
        observations : array_like of int, shape (n,), or list of episodes
            Non-negative integers; observations never seen in ``fit`` are fine.
        given : "predict", "context", int or None, default "predict"
            What the prediction is conditioned on: ``"predict"`` the output
            of :meth:`predict` (the context, or the top level's unit without
            a context layer); ``"context"`` the context (an error without a
            context layer); an int the units of that level (negative counts
            from the top: -1 is the top level); None nothing (the flat
            ``P(x_{t+1} | x_t)``).

        Returns
        -------
        ndarray of float64, shape (n - n_episodes, ``len(vocabulary_)`` + 1)
            One row per step ``t`` whose successor is in the same episode
            (``n - 1`` rows for one array; no prediction across an episode
            boundary), in order. Column ``j < len(vocabulary_)`` is the
            observation ``vocabulary_[j]``; the last column is every
            observation not seen in training. Rows sum to one. Memory:
            ``8 (len(vocabulary_) + 1)`` bytes per step (800 MB for 1M steps
            and 100 observations): :meth:`score` and :meth:`log_likelihood`
            never build this matrix.

        Raises
        ------
        InvalidParameterError
            For a ``given`` that names nothing of the model, or negative
            observations.
        CapacityError
            When the matrix does not fit in the available memory.
        """
        episodes, units, row = self._prediction_input(observations, given)
        return self.next_observation_model_._proba(episodes.symbols, episodes.within(), units,
                                                   row)

    def log_likelihood(self, observations: np.ndarray | Sequence[np.ndarray] | Episodes,
                       given: Given = "predict") -> np.ndarray:
        """The natural log of the probability :meth:`predict_next_proba`
        gives the observation that came next, conditioned on ``given`` (as
        there), per predicted step: float64 of shape ``(n - n_episodes,)``,
        without building the full matrix.

        Memory:
        :data:`~context_discovery.learning.outputs.PREDICTION_BYTES_PER_STEP`
        bytes a step, plus about 100 MB for the steps predicted at once
        (pieces of ``2**20``),
        checked before anything is computed.

        Raises
        ------
        InvalidParameterError
            As :meth:`predict_next_proba`.
        CapacityError
            When the steps do not fit in the available memory.
        """
        episodes, units, row = self._prediction_input(observations, given)
        model, n = self.next_observation_model_, episodes.n_steps
        symbols, starts = episodes.symbols, episodes.starts
        # predicted in pieces of steps (each read with the step after it), so
        # the look-ups' temporaries stay small; elementwise: the same numbers
        out = np.empty(int(n - np.count_nonzero(starts)), dtype=np.float64)
        done = 0
        for lo in range(0, max(n - 1, 0), _PIECE_STEPS):
            piece = slice(lo, min(lo + _PIECE_STEPS, n - 1) + 1)
            p = model._proba_of(symbols[piece], ~starts[piece][1:],
                                None if units is None else units[piece], row)
            out[done:done + p.shape[0]] = p
            done += p.shape[0]
        assert done == out.shape[0]
        return np.log(out, out=out)

    def score(self, observations: np.ndarray | Sequence[np.ndarray] | Episodes,
              y: None = None, given: Given = "predict") -> float:
        """Mean log-likelihood of the next observation per predicted step,
        conditioned on ``given`` (as in :meth:`predict_next_proba`: by
        default on the output of :meth:`predict`), in nats (higher is better,
        scikit-learn's convention): the mean of :meth:`log_likelihood`.

        ``-score / ln 2`` is the bits per step of
        :func:`context_discovery.metrics.bits_per_step` (``"conditioned"``, or
        ``"flat"`` with ``given=None``) for the training walk's units and
        these observations' units.

        Raises
        ------
        InvalidParameterError
            When no step can be predicted (no episode has two steps), or as
            :meth:`predict_next_proba`.
        CapacityError
            As :meth:`log_likelihood`.
        """
        log_p = self.log_likelihood(observations, given)
        if log_p.size == 0:
            raise InvalidParameterError("observations have no step to predict: score needs an "
                                        "episode of at least two steps")
        return float(np.mean(log_p))


def _walk(observations: object) -> Episodes | Chunks:
    """Observations checked once for ``fit`` and an output after it:
    :class:`Episodes`, or the chunks as they are (checked as they are read)."""
    return observations if isinstance(observations, Chunks) else as_episodes(observations)
