"""Bad inputs of online tracking (:class:`ContextTracker`): each raises its
``errors`` class with a message naming the argument and the bad value."""

from __future__ import annotations

import struct
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from sklearn.exceptions import NotFittedError

import context_discovery as cd
from context_discovery import _native
from context_discovery.errors import (
    FileFormatError,
    InvalidParameterError,
    InvalidTypeError,
    SequenceError,
)

_WALK = cd.simulate(cd.FourRooms(), 4_000, seed=0).observations
#: The levels' state (the native tracker's), and a model with a context layer.
_MODEL = cd.HierarchicalTransitionModel(n_clusters=(6, 2), n_restarts=1,
                                        n_contexts=None).fit(_WALK)
_GOOD = _MODEL.tracker().state()
_LAYERED = cd.HierarchicalTransitionModel(n_clusters=(6, 2), n_restarts=1,
                                          n_contexts=2).fit(_WALK)
_LAYERED_TRACKER = _LAYERED.tracker()
_LAYERED_TRACKER.update_many(_WALK)  # past its first context: a posterior in the state
_LAYERED_GOOD = _LAYERED_TRACKER.state()


def _corrupt_posterior() -> bytes:
    """The layered state with its posterior's last probability set to 2."""
    return _LAYERED_GOOD[:-8] + struct.pack("<d", 2.0)


def _tracker() -> object:
    return _MODEL.tracker()


def _with_bytes(edit: Callable[[bytearray], None]) -> bytes:
    state = bytearray(_GOOD)
    edit(state)
    return bytes(state)


def _set(**at: int) -> Callable[[bytearray], None]:
    """Overwrite the int64 at a byte offset (``o<offset>=value``)."""
    def edit(state: bytearray) -> None:
        for key, value in at.items():
            offset = int(key[1:])
            state[offset:offset + 8] = int(value).to_bytes(8, "little", signed=True)
    return edit


def _wrap(model: object = _MODEL, levels: object = (-1,), space: object = None) -> object:
    """A :class:`ContextObservation` of a FourRooms env (another observation
    space when ``space`` is given)."""
    from context_discovery.worlds.envs import ContextObservation, FourRoomsEnv
    env = FourRoomsEnv()
    if space is not None:
        env.observation_space = space
    return ContextObservation(env, model, levels=levels)


def _box() -> object:
    from gymnasium import spaces
    return spaces.Box(0.0, 1.0, (2,))


def _bad_file(tmp: Path) -> None:
    path = tmp / "state"
    path.write_bytes(b"not a state")
    _MODEL.tracker().load_state(path)


#: Offsets in a state: header 21 bytes, then per level prev (8), flags (1),
#: last node, last unit, active (8 each).
BAD_INPUTS: list[tuple[str, Callable[[], object], type[BaseException], str]] = [
    ("update-float", lambda: _MODEL.tracker().update(1.5), InvalidTypeError,
     r"^observation must be an integer, got float 1\.5$"),
    ("update-bool", lambda: _MODEL.tracker().update(True), InvalidTypeError,
     r"^observation must be an integer, got bool True$"),
    ("update-str", lambda: _MODEL.tracker().update("3"), InvalidTypeError,
     r"^observation must be an integer, got str '3'$"),
    ("update-array", lambda: _MODEL.tracker().update(np.array([1, 2])), InvalidTypeError,
     r"^observation must be an integer, got ndarray"),
    ("update-negative", lambda: _MODEL.tracker().update(-1), SequenceError,
     r"element 0 \(-1\) is out of range"),
    ("update-too-large", lambda: _MODEL.tracker().update(2**32), SequenceError,
     r"element 0 \(4294967296\) is out of range"),
    ("update-huge", lambda: _MODEL.tracker().update(2**70), SequenceError,
     r"the observation \(1180591620717411303424\) is out of range$"),
    ("update-huge-uint64", lambda: _MODEL.tracker().update(np.uint64(2**63)), SequenceError,
     r"the observation \(9223372036854775808\) is out of range$"),
    ("many-float", lambda: _MODEL.tracker().update_many(np.ones(3)), InvalidTypeError,
     r"^observations must hold integers, got dtype float64$"),
    ("many-2d", lambda: _MODEL.tracker().update_many(np.ones((2, 2), int)),
     InvalidParameterError, r"^observations must be 1-D, got shape \(2, 2\)$"),
    ("many-ragged", lambda: _MODEL.tracker().update_many([[1], [1, 2]]),
     InvalidParameterError, r"^observations must be a 1-D array of integers, got a ragged list$"),
    ("many-negative", lambda: _MODEL.tracker().update_many([3, -2]), SequenceError,
     r"element 1 \(-2\) is out of range"),
    ("many-strings", lambda: _MODEL.tracker().update_many(["a"]), InvalidTypeError,
     r"^observations must hold integers, got dtype <U1$"),
    ("state-str", lambda: _MODEL.tracker().set_state("abc"), InvalidTypeError,
     r"^state must be bytes, got a str$"),
    ("state-empty", lambda: _MODEL.tracker().set_state(b""), InvalidParameterError,
     r"^state is not a tracker state of this model: it does not start with"),
    ("state-truncated", lambda: _MODEL.tracker().set_state(_GOOD[:-3]), InvalidParameterError,
     r"bytes for 2 levels, expected \d+ for 2$"),
    ("state-version", lambda: _MODEL.tracker().set_state(
        _with_bytes(lambda s: s.__setitem__(4, 7))), InvalidParameterError,
     r"version 7, expected 1$"),
    ("state-other-model", lambda: _MODEL.tracker().set_state(
        _with_bytes(lambda s: s.__setitem__(9, s[9] ^ 1))), InvalidParameterError,
     r"it was saved from another model$"),
    ("state-episode-flag", lambda: _MODEL.tracker().set_state(
        _with_bytes(lambda s: s.__setitem__(20, 5))), InvalidParameterError,
     r"episode flag 5$"),
    ("state-flags", lambda: _MODEL.tracker().set_state(
        _with_bytes(lambda s: s.__setitem__(29, 4))), InvalidParameterError,
     r"level 0's flags are 4$"),
    ("state-prev", lambda: _MODEL.tracker().set_state(_with_bytes(_set(o21=2**40))),
     InvalidParameterError, r"level 0's previous symbol is 1099511627776, out of range"),
    ("state-last-node", lambda: _MODEL.tracker().set_state(_with_bytes(_set(o30=10**6))),
     InvalidParameterError, r"level 0's last node is 1000000, out of range"),
    ("state-last-unit", lambda: _MODEL.tracker().set_state(_with_bytes(_set(o38=-5))),
     InvalidParameterError, r"level 0's last unit is -5, out of range"),
    ("state-active", lambda: _MODEL.tracker().set_state(_with_bytes(_set(o46=6))),
     InvalidParameterError, r"level 0's active unit is 6, out of range"),
    ("state-top-active", lambda: _MODEL.tracker().set_state(_with_bytes(_set(o79=2))),
     InvalidParameterError, r"level 1's active unit is 2, out of range"),
    ("env-model-none", lambda: _wrap(model=None), InvalidTypeError,
     r"^model must be a HierarchicalTransitionModel, got NoneType$"),
    ("env-model-unfitted", lambda: _wrap(model=cd.HierarchicalTransitionModel()),
     NotFittedError, r"is not fitted yet"),
    ("env-level-too-high", lambda: _wrap(levels=(2,)), InvalidParameterError,
     r"^levels\[0\] must be an integer in \[-2, 1\], got 2$"),
    ("env-level-too-low", lambda: _wrap(levels=(0, -3)), InvalidParameterError,
     r"^levels\[1\] must be an integer in \[-2, 1\], got -3$"),
    ("env-level-float", lambda: _wrap(levels=(0.5,)), InvalidTypeError,
     r"^levels\[0\] must be an integer in \[-2, 1\], got float 0\.5$"),
    ("env-level-int", lambda: _wrap(levels=1), InvalidTypeError,
     r"^levels must be a sequence of integers \(one per level\), got int 1$"),
    ("env-no-levels", lambda: _wrap(levels=()), InvalidParameterError,
     r"^levels must hold at least 1 integer\(s\), got \(\)$"),
    ("env-continuous", lambda: _wrap(space=_box()), InvalidTypeError,
     r"^observations must be discrete \(Discrete, MultiBinary or MultiDiscrete\), got Box"),
    ("native-dtype", lambda: _native.Tracker([], [], True, "uint8"), InvalidParameterError,
     r"^dtype must be 'int8', 'int16', 'int32' or 'int64', got \"uint8\"$"),
    ("native-pairs-array", lambda: _native.Tracker(np.zeros((1, 2), np.int64), [], True, "int8"),
     InvalidTypeError, r"^pairs must be a list of arrays \(one per level\)"),
    ("native-unit-too-large", lambda: _native.Tracker(
        [np.array([[0, 1]])], [np.array([300])], True, "int8"), InvalidParameterError,
     r"^dtype int8 cannot hold unit 300 \(node 0 of level 0\)$"),
    ("layered state of the levels only", lambda: _LAYERED.tracker().set_state(_GOOD),
     InvalidParameterError, r"context layer's part is missing or truncated"),
    ("layered state truncated", lambda: _LAYERED.tracker().set_state(_LAYERED_GOOD[:-3]),
     InvalidParameterError, r"context layer's part is missing or truncated"),
    ("layered posterior corrupt", lambda: _LAYERED.tracker().set_state(_corrupt_posterior()),
     InvalidParameterError, r"context layer's part is corrupt"),
    ("layered state a str", lambda: _LAYERED.tracker().set_state("state"), InvalidTypeError,
     r"state must be bytes, got a str"),
]


@pytest.mark.parametrize(("call", "error", "match"),
                         [row[1:] for row in BAD_INPUTS], ids=[row[0] for row in BAD_INPUTS])
def test_bad_input(call: Callable[[], object], error: type[BaseException], match: str) -> None:
    with pytest.raises(error, match=match):
        call()


def test_corrupt_file(tmp_path: Path) -> None:
    with pytest.raises(FileFormatError, match=r"state: state is not a tracker state of this "
                                              r"model: it does not start with"):
        _bad_file(tmp_path)


def test_a_refused_state_leaves_the_tracker_unchanged() -> None:
    tracker = _MODEL.tracker()
    walk = cd.simulate(cd.FourRooms(), 200, seed=5).observations
    tracker.update_many(walk[:100])
    before = tracker.state()
    with pytest.raises(InvalidParameterError):
        tracker.set_state(_with_bytes(_set(o46=6)))
    assert tracker.state() == before
