"""Online tracking: the units of every level and the context, one
observation (or one chunk) at a time, as an agent sees its stream.

:meth:`HierarchicalTransitionModel.tracker
<context_discovery.learning.hierarchy.HierarchicalTransitionModel.tracker>`
returns a :class:`ContextTracker`. It runs the same native level chain as
``transform`` and keeps its state (a few words per level) between calls, so
fed a stream in any split into chunks, with :meth:`ContextTracker.reset` at
each episode start, it gives exactly ``transform`` (and ``predict``) of the
whole stream::

    tracker = model.tracker()
    units = tracker.update(observation)        # (n_levels,): this step's units
    context = tracker.context                  # this step's context (predict)
    block = tracker.update_many(observations)  # (n_levels, n): like transform
    block, contexts = tracker.update_many(observations, contexts=True)
    tracker.reset()                            # an episode boundary
    saved = tracker.state()                    # bytes; later:
    model.tracker().set_state(saved)           # continues exactly

The context layer's filter runs in the native tracker too, in the same
call as the levels, and the state is one versioned blob owned by the native
core (levels and contexts, with a checksum). A call that fails (a bad
observation, Ctrl-C) leaves the tracker as it was. A tracker follows one
stream: give each thread its own. A single ``update`` costs well under a
microsecond from Python, context layer included, and ``update_many`` runs
the chain at about the speed of ``transform`` (see
``benches/bench_levels.py --tracker``).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import IO, Literal, overload

import numpy as np

from .. import _native
from ..errors import FileFormatError, InvalidParameterError, InvalidTypeError
from ..files import atomic_write, resolve_path
from ..validation import as_int_array, is_integer
from .contexts import ContextLayer
from .levels import Level, units_dtype

__all__ = ["ContextTracker"]


class ContextTracker:
    """The units of every level of a fitted model, and its context, updated
    step by step.

    Create it with ``model.tracker()``. A new tracker (and one just
    :meth:`reset`) is at the start of an episode: every unit is -1 until its
    level's first event, as in ``transform``, and the context -1 until the
    context layer's first event, as in ``predict``. An observation never
    seen in ``fit`` emits no event (the units stay the last known ones).

    A tracker is not shared between threads: a call while another thread's
    call is running on the same tracker raises
    :class:`~context_discovery.errors.InvalidParameterError` (the tracker is
    in use), never waits for it or mixes the two streams.

    Parameters
    ----------
    levels : sequence of :class:`~context_discovery.learning.levels.Level`
        The fitted levels, bottom first (``model.levels_``).
    collapse : bool
        The model's ``collapse_repeats``.
    context_layer : ContextLayer, optional
        The model's context layer, filtered in the same calls (:attr:`context`).

    Attributes
    ----------
    n_levels : int
        The length of one step's units: the model's levels (``n_levels_``).
    dtype : numpy.dtype
        The dtype of the units and the contexts: that of ``transform``'s output.
    """

    def __init__(self, levels: Sequence[Level], collapse: bool,
                 context_layer: ContextLayer | None = None) -> None:
        self.dtype = np.dtype(units_dtype(levels))
        layer = context_layer
        context = None if layer is None else (
            layer.level, np.ascontiguousarray(layer.emission, dtype=np.float64),
            np.ascontiguousarray(layer.transmat, dtype=np.float64),
            np.ascontiguousarray(layer.start, dtype=np.float64))
        self._native = _native.Tracker([lv.pairs for lv in levels], [lv.units for lv in levels],
                                       bool(collapse), self.dtype.name, context)
        self.n_levels: int = self._native.n_levels
        self._layered = layer is not None

    def update(self, observation: int | np.integer) -> np.ndarray:
        """Feed one observation.

        Parameters
        ----------
        observation : int
            A non-negative integer symbol (as in ``transform``).

        Returns
        -------
        units : ndarray of shape (n_levels,), dtype ``self.dtype``
            The unit active at every level after this step (a new array);
            the context is :attr:`context`.
        """
        # a plain int, the common case, skips the slower general check
        if type(observation) is not int and not is_integer(observation):
            raise InvalidTypeError(f"observation must be an integer, got "
                                   f"{type(observation).__name__} {observation!r}")
        return self._native.update(observation)

    @property
    def context(self) -> int:
        """The context after the last step fed: ``predict``'s value at that
        step (-1 before the context layer's first event in the episode).

        Raises
        ------
        InvalidParameterError
            When the model has no context layer (``n_contexts=None``).
        """
        context = self._native.context
        if context is None:
            raise InvalidParameterError(
                "the tracker has no context: the model has no context layer (n_contexts=None); "
                "its top level's unit is update(observation)[-1]")
        return context

    @overload
    def update_many(self, observations: object,
                    contexts: Literal[False] = False) -> np.ndarray: ...

    @overload
    def update_many(self, observations: object,
                    contexts: Literal[True]) -> tuple[np.ndarray, np.ndarray]: ...

    def update_many(self, observations: object,
                    contexts: bool = False) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        """Feed a chunk of observations of the current episode.

        Parameters
        ----------
        observations : array_like of int, shape (n,)
            Non-negative integer symbols; a 1-D C-contiguous integer array is
            read in place.
        contexts : bool, default False
            Also return the context of each step (an
            :class:`~context_discovery.errors.InvalidParameterError` without a
            context layer). The context layer is filtered either way.

        Returns
        -------
        units : ndarray of shape (n_levels, n), dtype ``self.dtype``
            ``units[l, t]``: the unit of level ``l`` after step ``t`` of the
            chunk, shaped like ``transform``'s output.
        contexts : ndarray of shape (n,), dtype ``self.dtype``
            With ``contexts=True``: the context after each step, as
            ``predict`` gives it.

        Raises
        ------
        SequenceError
            When an observation is negative or too large; the message gives
            its index in ``observations``. The tracker is then unchanged (no
            step of the chunk is consumed), as after any other error.
        """
        if contexts and not self._layered:
            raise InvalidParameterError(
                "contexts=True needs a context layer, and the model has none (n_contexts=None)")
        units, labels = self._update(as_int_array(observations, "observations"))
        if not contexts:
            return units
        assert labels is not None
        return units, labels

    def _update(self, observations: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """:meth:`update_many`'s kernel, for a checked 1-D integer array (the
        chunks of :class:`~context_discovery.learning.chunks.Chunks`, checked
        as they are read): the units, and the contexts with a context layer
        (None without). Negative or too large symbols are still refused by
        the Rust core, the tracker unchanged."""
        return self._native.update_many(np.ascontiguousarray(observations))

    def reset(self) -> None:
        """An episode boundary: the next observation starts a new episode."""
        self._native.reset()

    def state(self) -> bytes:
        """The tracker's state, to continue later with :meth:`set_state`.

        Returns
        -------
        bytes
            One blob of the native core: a few words per level and the
            context filter's state, versioned (layout version
            ``_native.Tracker.state_version``), tied to this model and ending
            with a checksum.
        """
        return self._native.state()

    def set_state(self, state: bytes) -> None:
        """Continue from a :meth:`state` of a tracker of the same model.

        Raises
        ------
        InvalidTypeError
            When ``state`` is not bytes.
        FileFormatError
            When it is not a state of this model (corrupt, truncated, another
            layout version or another model); the tracker is then unchanged.
            (A subclass of ``InvalidParameterError``.)
        """
        self._native.set_state(state)

    def save_state(self, path: str | os.PathLike[str]) -> Path:
        """Write :meth:`state` to ``path`` atomically; returns the path."""
        state = self.state()

        def write(fh: IO[bytes]) -> None:
            fh.write(state)

        return atomic_write(path, write)

    def load_state(self, path: str | os.PathLike[str]) -> None:
        """Continue from a state written by :meth:`save_state`.

        Only a regular file is opened (a FIFO or a device is refused before
        it is opened), and no more than a state of this tracker's size is
        read from it.

        Raises
        ------
        FileNotFoundError
            When there is no file.
        FileFormatError
            When the file is not a regular file or not a state of a tracker
            of this model.
        """
        what = "tracker state file"
        file = resolve_path(path, what)
        size = len(self.state())
        with open(file, "rb") as fh:
            # one byte more than a state: a longer file is refused as such
            state = fh.read(size + 1)
        try:
            self.set_state(state)
        except FileFormatError as err:
            raise FileFormatError(f"{file}: {err}") from None
