"""Online tracking: the units of every level, one observation (or one chunk)
at a time, as an agent sees its stream.

:meth:`HierarchicalTransitionModel.tracker
<context_discovery.learning.hierarchy.HierarchicalTransitionModel.tracker>`
returns a :class:`ContextTracker`. It runs the same native level chain as
``transform`` and keeps its state (a few words per level) between calls, so
fed a stream in any split into chunks, with :meth:`ContextTracker.reset` at
each episode start, it gives exactly ``transform`` of the whole stream::

    tracker = model.tracker()
    units = tracker.update(observation)        # (n_levels,): this step's units
    block = tracker.update_many(observations)  # (n_levels, n): like transform
    tracker.reset()                            # an episode boundary
    saved = tracker.state()                    # bytes; later:
    model.tracker().set_state(saved)           # continues exactly

A single ``update`` costs well under a microsecond from Python and
``update_many`` runs the chain at the speed of ``transform`` (see
``benches/bench_levels.py``).
"""

from __future__ import annotations

import os
import struct
from collections.abc import Sequence
from pathlib import Path
from typing import IO

import numpy as np

from .. import _native
from ..errors import FileFormatError, InvalidParameterError, InvalidTypeError
from ..files import atomic_write
from ..validation import as_int_array, is_integer
from .contexts import FRESH, ContextLayer, FilterState
from .levels import Level, units_dtype

__all__ = ["ContextTracker"]

#: Marks the context layer's part of a tracker state.
_CONTEXT_MAGIC = b"CDCX"


class ContextTracker:
    """The units of every level of a fitted model, updated step by step.

    Create it with ``model.tracker()``. A new tracker (and one just
    :meth:`reset`) is at the start of an episode: every unit is -1 until its
    level's first event, as in ``transform``. An observation never seen in
    ``fit`` emits no event (the units stay the last known ones).

    Parameters
    ----------
    levels : sequence of :class:`~context_discovery.learning.levels.Level`
        The fitted levels, bottom first (``model.levels_``).
    collapse : bool
        The model's ``collapse_repeats``.
    context_layer : ContextLayer, optional
        The model's context layer: its context is the last entry of each
        step's units, as in ``transform``.

    Attributes
    ----------
    n_levels : int
        The length of one step's units: the levels, and the context layer
        when there is one (``model.n_outputs_``).
    dtype : numpy.dtype
        The dtype of the units: that of ``transform``'s output.
    """

    def __init__(self, levels: Sequence[Level], collapse: bool,
                 context_layer: ContextLayer | None = None) -> None:
        self.dtype = np.dtype(units_dtype(levels))
        self._native = _native.Tracker([lv.pairs for lv in levels], [lv.units for lv in levels],
                                       bool(collapse), self.dtype.name)
        self._layer = context_layer
        self._context: FilterState = FRESH
        self.n_levels: int = self._native.n_levels + (context_layer is not None)

    def update(self, observation: int | np.integer) -> np.ndarray:
        """Feed one observation.

        Parameters
        ----------
        observation : int
            A non-negative integer symbol (as in ``transform``).

        Returns
        -------
        units : ndarray of shape (n_levels,), dtype ``self.dtype``
            The unit active at every level after this step (a new array).
        """
        if not is_integer(observation):
            raise InvalidTypeError(f"observation must be an integer, got "
                                   f"{type(observation).__name__} {observation!r}")
        units = self._native.update(observation)
        if self._layer is None:
            return units
        level = self._layer.level
        if int(units[level]) != self._context.unit:  # a context event
            _, self._context = self._layer.follow(units[level:level + 1], self._context)
        out = np.empty(self.n_levels, dtype=self.dtype)
        out[:-1] = units
        out[-1] = self._context.label
        return out

    def update_many(self, observations: object) -> np.ndarray:
        """Feed a chunk of observations of the current episode.

        Parameters
        ----------
        observations : array_like of int, shape (n,)
            Non-negative integer symbols; a 1-D C-contiguous integer array is
            read in place.

        Returns
        -------
        units : ndarray of shape (n_levels, n), dtype ``self.dtype``
            ``units[l, t]``: the unit of level ``l`` after step ``t`` of the
            chunk, shaped like ``transform``'s output.
        """
        seq = np.ascontiguousarray(as_int_array(observations, "observations"))
        units = self._native.update_many(seq)
        if self._layer is None:
            return units
        contexts, self._context = self._layer.follow(units[self._layer.level], self._context)
        return np.concatenate([units, contexts[None].astype(self.dtype)])

    def reset(self) -> None:
        """An episode boundary: the next observation starts a new episode."""
        self._native.reset()
        self._context = FRESH

    def state(self) -> bytes:
        """The tracker's state, to continue later with :meth:`set_state`.

        Returns
        -------
        bytes
            A few words per level, versioned (layout version
            ``_native.Tracker.state_version``) and tied to this model; with a
            context layer, followed by the filter's state (the 4 bytes ``CDCX``,
            the unit, the context and the posterior).
        """
        if self._layer is None:
            return self._native.state()
        ctx, k = self._context, self._layer.n_contexts
        posterior = np.zeros(k) if ctx.posterior is None else ctx.posterior
        trailer = struct.pack(f"<4sqqB{k}d", _CONTEXT_MAGIC, ctx.unit, ctx.label,
                              ctx.posterior is not None, *posterior)
        return bytes(self._native.state()) + trailer

    def set_state(self, state: bytes) -> None:
        """Continue from a :meth:`state` of a tracker of the same model.

        Raises
        ------
        InvalidTypeError
            When ``state`` is not bytes.
        InvalidParameterError
            When it is not a state of this model (corrupt, truncated, another
            layout version or another model); the tracker is then unchanged.
        """
        if self._layer is None:
            self._native.set_state(state)
            return
        if not isinstance(state, bytes):
            raise InvalidTypeError(f"state must be bytes, got a {type(state).__name__}")
        context, size = self._context_state(state)
        self._native.set_state(state[:-size])
        self._context = context

    def _context_state(self, state: bytes) -> tuple[FilterState, int]:
        """The filter's state at the end of ``state`` and its size in bytes."""
        assert self._layer is not None
        k = self._layer.n_contexts
        size = struct.calcsize(f"<4sqqB{k}d")
        if len(state) <= size or state[-size:-size + 4] != _CONTEXT_MAGIC:
            raise InvalidParameterError("state is not a state of this model's tracker (its "
                                        "context layer's part is missing or truncated)")
        _, unit, label, known, *posterior = struct.unpack(f"<4sqqB{k}d", state[-size:])
        post = np.array(posterior)
        ok = (-1 <= unit < self._layer.n_units and -1 <= label < k
              and (not known or (np.all(np.isfinite(post)) and post.min() >= 0
                                 and abs(post.sum() - 1.0) < 1e-9)))
        if not ok:
            raise InvalidParameterError("state is not a state of this model's tracker (its "
                                        "context layer's part is corrupt)")
        return FilterState(int(unit), int(label), post if known else None), size

    def save_state(self, path: str | os.PathLike[str]) -> Path:
        """Write :meth:`state` to ``path`` atomically; returns the path."""
        state = self.state()

        def write(fh: IO[bytes]) -> None:
            fh.write(state)

        return atomic_write(path, write)

    def load_state(self, path: str | os.PathLike[str]) -> None:
        """Continue from a state written by :meth:`save_state`.

        Raises
        ------
        FileNotFoundError
            When there is no file.
        FileFormatError
            When the file is not a state of a tracker of this model.
        """
        state = Path(path).read_bytes()
        try:
            self.set_state(state)
        except InvalidParameterError as err:
            raise FileFormatError(f"{os.fspath(path)}: {err}") from None
