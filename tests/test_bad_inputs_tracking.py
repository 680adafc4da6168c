"""Bad inputs of online tracking (:class:`ContextTracker`): each raises its
``errors`` class with a message naming the argument and the bad value."""

from __future__ import annotations

import math
import os
import re
import signal
import struct
import threading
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
from context_discovery.learning.evaluation import unit_rows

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


def _seal(state: bytearray) -> bytes:
    """``state`` with its checksum (FNV-1a of every byte before its last 8)
    made right again: a test of the fields behind the checksum."""
    h = 0xCBF29CE484222325
    for b in state[:-8]:
        h = ((h ^ b) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    state[-8:] = h.to_bytes(8, "little")
    return bytes(state)


def _tracker() -> object:
    return _MODEL.tracker()


def _with_bytes(edit: Callable[[bytearray], None], good: bytes = _GOOD) -> bytes:
    state = bytearray(good)
    edit(state)
    return _seal(state)


def _set(**at: int) -> Callable[[bytearray], None]:
    """Overwrite the int64 at a byte offset (``o<offset>=value``)."""
    def edit(state: bytearray) -> None:
        for key, value in at.items():
            offset = int(key[1:])
            state[offset:offset + 8] = int(value).to_bytes(8, "little", signed=True)
    return edit


#: Where the layered state's context part starts: after the header (21
#: bytes) and one record (33 bytes) per level; then the number of contexts
#: (4 bytes), the unit, the label (8 each) and the posterior.
_CTX = 21 + 33 * int.from_bytes(_LAYERED_GOOD[16:20], "little")


def _layered(edit: Callable[[bytearray], None]) -> Callable[[], object]:
    """Restoring the layered state edited by ``edit`` (and sealed)."""
    return lambda: _LAYERED.tracker().set_state(_with_bytes(edit, _LAYERED_GOOD))


#: The context in the layered state, and the state of a fresh layered tracker.
_LABEL = int.from_bytes(_LAYERED_GOOD[_CTX + 12:_CTX + 20], "little", signed=True)
_LAYERED_FRESH = _LAYERED.tracker().state()


def _fresh(edit: Callable[[bytearray], None]) -> Callable[[], object]:
    """Restoring the fresh layered state edited by ``edit`` (and sealed)."""
    return lambda: _LAYERED.tracker().set_state(_with_bytes(edit, _LAYERED_FRESH))


def _posterior(*values: float) -> Callable[[bytearray], None]:
    def edit(state: bytearray) -> None:
        state[_CTX + 20:_CTX + 20 + 8 * len(values)] = struct.pack(f"<{len(values)}d", *values)
    return edit


#: A native tracker's arguments: one level of two nodes with units 0 and 1.
_ONE_LEVEL = ([np.array([[0, 1], [1, 0]])], [np.array([0, 1])], True, "int8")


def _context(level: int = 0, v: int = 2) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
    """A native tracker's context argument: two contexts over ``v`` units."""
    return level, np.full((2, v + 1, v), 1 / v), np.eye(2), np.full(2, 0.5)


def _wrap(model: object = _MODEL, levels: object = (-1,), space: object = None,
          predict: object = True) -> object:
    """A :class:`ContextObservation` of a FourRooms env (another observation
    space when ``space`` is given)."""
    from context_discovery.agents import ContextObservation
    from context_discovery.worlds.envs import FourRoomsEnv
    env = FourRoomsEnv()
    if space is not None:
        env.observation_space = space
    return ContextObservation(env, model, levels=levels, predict=predict)  # type: ignore[arg-type]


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
    ("state-empty", lambda: _MODEL.tracker().set_state(b""), FileFormatError,
     r"^state is not a tracker state of this model: it does not start with"),
    ("state-truncated", lambda: _MODEL.tracker().set_state(_GOOD[:-3]), FileFormatError,
     r"its checksum does not match \(corrupt or truncated\)$"),
    ("state-longer", lambda: _MODEL.tracker().set_state(
        _with_bytes(lambda s: s.__setitem__(slice(21, 21), b"\0"))), FileFormatError,
     r"100 bytes for 2 levels, expected 99 for 2$"),
    ("state-version", lambda: _MODEL.tracker().set_state(
        _with_bytes(lambda s: s.__setitem__(4, 7))), FileFormatError,
     r"it has layout version 7, this version of context-discovery reads version 2$"),
    # a state of the first layout (no context part, no checksum)
    ("state-version-1", lambda: _MODEL.tracker().set_state(
        _GOOD[:4] + (1).to_bytes(4, "little") + _GOOD[8:-12]), FileFormatError,
     r"it has layout version 1, this version of context-discovery reads version 2$"),
    ("state-other-model", lambda: _MODEL.tracker().set_state(
        _with_bytes(lambda s: s.__setitem__(9, s[9] ^ 1))), FileFormatError,
     r"it was saved from another model$"),
    ("state-episode-flag", lambda: _MODEL.tracker().set_state(
        _with_bytes(lambda s: s.__setitem__(20, 5))), FileFormatError,
     r"episode flag 5$"),
    ("state-flags", lambda: _MODEL.tracker().set_state(
        _with_bytes(lambda s: s.__setitem__(29, 4))), FileFormatError,
     r"level 0's flags are 4$"),
    ("state-prev", lambda: _MODEL.tracker().set_state(_with_bytes(_set(o21=2**40))),
     FileFormatError, r"level 0's previous symbol is 1099511627776, out of range"),
    ("state-last-node", lambda: _MODEL.tracker().set_state(_with_bytes(_set(o30=10**6))),
     FileFormatError, r"level 0's last node is 1000000, out of range"),
    ("state-last-unit", lambda: _MODEL.tracker().set_state(_with_bytes(_set(o38=-5))),
     FileFormatError, r"level 0's last unit is -5, out of range"),
    ("state-active", lambda: _MODEL.tracker().set_state(_with_bytes(_set(o46=6))),
     FileFormatError, r"level 0's active unit is 6, out of range"),
    ("state-top-active", lambda: _MODEL.tracker().set_state(_with_bytes(_set(o79=2))),
     FileFormatError, r"level 1's active unit is 2, out of range"),
    ("state-contexts", lambda: _MODEL.tracker().set_state(
        _with_bytes(lambda s: s.__setitem__(87, 2))), FileFormatError, r"it has 2 contexts$"),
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
    ("env-nothing-to-add", lambda: _wrap(levels=(), predict=False), InvalidParameterError,
     r"^ContextObservation has nothing to add: give levels or predict=True$"),
    ("env-predict-a-string", lambda: _wrap(predict="yes"), InvalidTypeError,
     r"^predict must be True or False, got str 'yes'$"),
    ("env-continuous", lambda: _wrap(space=_box()), InvalidTypeError,
     r"^observations must be discrete \(Discrete, MultiBinary or MultiDiscrete\), got Box"),
    ("native-dtype", lambda: _native.Tracker([], [], True, "uint8"), InvalidParameterError,
     r"^dtype must be 'int8', 'int16', 'int32' or 'int64', got \"uint8\"$"),
    ("native-pairs-array", lambda: _native.Tracker(np.zeros((1, 2), np.int64), [], True, "int8"),
     InvalidTypeError, r"^pairs must be a list of arrays \(one per level\)"),
    ("native-unit-too-large", lambda: _native.Tracker(
        [np.array([[0, 1]])], [np.array([300])], True, "int8"), InvalidParameterError,
     r"^dtype int8 cannot hold unit 300 \(node 0 of level 0\)$"),
    ("native-context-int", lambda: _native.Tracker(*_ONE_LEVEL, context=5), InvalidTypeError,
     r"^context must be \(level, emission, transmat, start\), got a int$"),
    ("native-context-level", lambda: _native.Tracker(*_ONE_LEVEL, context=_context(level=3)),
     InvalidParameterError, r"^the context layer's level is 3, the model has 1 levels$"),
    ("native-context-units", lambda: _native.Tracker(*_ONE_LEVEL, context=_context(v=1)),
     InvalidParameterError, r"^level 0 has unit 1, the context layer has 1 units$"),
    ("native-context-emission", lambda: _native.Tracker(
        *_ONE_LEVEL, context=(0, np.full((2, 3, 1), 0.5), np.eye(2), np.full(2, 0.5))),
     InvalidParameterError, r"^emission must be 2 x 2 x 1 \(2 contexts, 1 units\), got 6 values$"),
    ("layered state of the levels only", lambda: _LAYERED.tracker().set_state(_GOOD),
     FileFormatError, r"it was saved from another model$"),
    ("layered state truncated", lambda: _LAYERED.tracker().set_state(_LAYERED_GOOD[:-3]),
     FileFormatError, r"its checksum does not match"),
    ("layered posterior above 1", _layered(_posterior(0.0, 2.0)), FileFormatError,
     r"its context part's posterior \[0\.0, 2\.0\] is not a distribution$"),
    ("layered posterior nan", _layered(_posterior(math.nan, 1.0)), FileFormatError,
     r"its context part's posterior \[NaN, 1\.0\] is not a distribution$"),
    ("layered posterior negative", _layered(_posterior(-0.5, 1.5)), FileFormatError,
     r"is not a distribution$"),
    ("layered label not the most probable",
     _layered(_posterior(0.25, 0.75) if _LABEL == 0 else _posterior(0.75, 0.25)),
     FileFormatError, r"its context part has context \d, its posterior's most probable is \d$"),
    ("layered no unit but a label", _layered(_set(**{f"o{_CTX + 4}": -1, f"o{_CTX + 12}": 1})),
     FileFormatError, r"its context part has unit -1, the level's unit is \d+$"),
    ("layered fresh with a label", _fresh(_set(**{f"o{_CTX + 12}": 1})), FileFormatError,
     r"its context part has unit -1 and context 1 \(both or neither must be -1\)$"),
    ("layered fresh with a posterior", _fresh(_posterior(1.0, 0.0)), FileFormatError,
     r"its context part has a posterior before any event$"),
    ("layered unit out of range", _layered(_set(**{f"o{_CTX + 4}": 99})), FileFormatError,
     r"its context part has unit 99 and context \d, out of range for \d+ units and 2 "
     r"contexts$"),
    ("layered label out of range", _layered(_set(**{f"o{_CTX + 12}": 2})), FileFormatError,
     r"out of range for \d+ units and 2 contexts$"),
    ("layered contexts", _layered(lambda s: s.__setitem__(_CTX, 3)), FileFormatError,
     r"it has 3 contexts$"),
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


@pytest.mark.parametrize("model", [_MODEL, _LAYERED], ids=["levels", "layered"])
def test_a_failed_update_many_leaves_the_tracker_unchanged(
        model: cd.HierarchicalTransitionModel) -> None:
    """A bad observation in a chunk consumes none of it (levels and
    contexts alike), and the message gives its index in the chunk, not since
    the tracker's creation."""
    walk = cd.simulate(cd.FourRooms(), 3_000, seed=6).observations.astype(np.int64)
    tracker = model.tracker()
    layered = model.context_layer_ is not None
    head = _rows(tracker, walk[:1_000], layered)
    before = tracker.state()
    chunk = walk[1_000:2_000].copy()
    chunk[500] = -1
    with pytest.raises(SequenceError, match=r"element 500 \(-1\) is out of range"):
        tracker.update_many(chunk)
    assert tracker.state() == before
    with pytest.raises(SequenceError, match=r"element 0 \(-1\) is out of range"):
        tracker.update(-1)
    assert tracker.state() == before
    # the corrected chunk is fed once: the units are transform's, the contexts predict's
    rest = _rows(tracker, walk[1_000:], layered)
    np.testing.assert_array_equal(np.concatenate([head, rest], axis=1), unit_rows(model, walk))


def _rows(tracker: object, observations: np.ndarray, layered: bool) -> np.ndarray:
    """The tracker's units of a chunk, and with a context layer its contexts last."""
    if not layered:
        return tracker.update_many(observations)  # type: ignore[attr-defined]
    units, contexts = tracker.update_many(observations, contexts=True)  # type: ignore[attr-defined]
    return np.concatenate([units, contexts[None]])


def test_a_failed_long_update_many_leaves_the_tracker_unchanged() -> None:
    """A bad observation in a later native chunk of a long call (2**20 steps
    a chunk) does not leave the earlier chunks consumed."""
    walk = np.resize(_WALK.astype(np.int64), 1_200_000)
    tracker = _LAYERED.tracker()
    tracker.update_many(walk[:10])
    before = tracker.state()
    walk[1_100_000] = -3
    with pytest.raises(SequenceError, match=r"element 1100000 \(-3\) is out of range"):
        tracker.update_many(walk)
    assert tracker.state() == before


@pytest.mark.parametrize("good", [_GOOD, _LAYERED_GOOD, _LAYERED_FRESH],
                         ids=["levels", "layered", "layered-fresh"])
def test_every_single_bit_flip_is_refused(good: bytes, tmp_path: Path) -> None:
    model = _MODEL if good is _GOOD else _LAYERED
    tracker = model.tracker()
    tracker.set_state(good)
    assert len(good) * 8 >= 700
    for bit in range(len(good) * 8):
        state = bytearray(good)
        state[bit // 8] ^= 1 << (bit % 8)
        with pytest.raises(FileFormatError):
            tracker.set_state(bytes(state))
        assert tracker.state() == good, bit
    # and from a file, named in the message
    path = tmp_path / "flipped.state"
    path.write_bytes(bytes([good[0] ^ 1]) + good[1:])
    with pytest.raises(FileFormatError, match=rf"^{re.escape(str(path))}: state is not"):
        tracker.load_state(path)


def test_load_state_refuses_a_device() -> None:
    if not Path("/dev/zero").exists():
        pytest.skip("no /dev/zero")
    with pytest.raises(FileFormatError, match=r"^/dev/zero is not a tracker state file: it is "
                                              r"not a regular file$"):
        _MODEL.tracker().load_state("/dev/zero")


def test_load_state_refuses_a_fifo_without_opening_it(tmp_path: Path) -> None:
    if not hasattr(os, "mkfifo"):
        pytest.skip("no FIFOs here")
    fifo = tmp_path / "state.fifo"
    os.mkfifo(fifo)
    errors: list[BaseException] = []

    def load() -> None:
        try:
            _MODEL.tracker().load_state(fifo)
        except BaseException as err:  # noqa: BLE001 - handed to the test thread
            errors.append(err)

    worker = threading.Thread(target=load, daemon=True)
    worker.start()
    worker.join(10)
    if worker.is_alive():
        # it opened the FIFO and blocks: open the other end to free it
        os.close(os.open(fifo, os.O_WRONLY | os.O_NONBLOCK))
        worker.join(10)
        pytest.fail("load_state opened a FIFO and blocked")
    assert len(errors) == 1 and isinstance(errors[0], FileFormatError), errors
    assert str(errors[0]) == f"{fifo} is not a tracker state file: it is not a regular file"


def test_a_tracker_used_by_two_threads_says_so() -> None:
    """While one thread's long ``update_many`` runs with the interpreter
    released, another thread's call on the same tracker raises a clear
    error (not PyO3's bare "Already borrowed") and leaves it alone."""
    walk = np.resize(_WALK.astype(np.uint8), 6_000_000)
    tracker = _LAYERED.tracker()
    refused: list[InvalidParameterError] = []
    for _ in range(5):  # the other thread may finish before this one gets in
        worker = threading.Thread(target=tracker.update_many, args=(walk,))
        worker.start()
        while worker.is_alive() and not refused:
            try:
                tracker.update(0)
            except InvalidParameterError as err:
                refused.append(err)
        worker.join()
        if refused:
            break
    assert refused, "the two threads never met"
    assert str(refused[0]) == ("the tracker is in use by another thread: a tracker follows "
                               "one stream, give each thread its own (model.tracker())")


class _Interrupted(Exception):
    """Raised by the test's SIGINT handler (not KeyboardInterrupt, which
    would stop the whole session if it came late)."""


@pytest.mark.skipif(not hasattr(signal, "pthread_kill"), reason="no pthread_kill here")
def test_ctrl_c_in_update_many_leaves_the_tracker_unchanged() -> None:
    """Ctrl-C between the native chunks of a long call stops it, and the
    chunks already fed are undone."""
    walk = np.resize(_WALK.astype(np.uint8), 20_000_000)
    tracker = _LAYERED.tracker()
    tracker.update_many(walk[:1_000])
    before = tracker.state()

    def handler(signum: int, frame: object) -> None:
        raise _Interrupted

    old = signal.signal(signal.SIGINT, handler)
    main = threading.main_thread().ident
    assert main is not None
    timer = threading.Timer(0.02, signal.pthread_kill, (main, signal.SIGINT))
    try:
        with pytest.raises(_Interrupted):
            timer.start()
            tracker.update_many(walk)
            timer.join()  # the call finished first: the signal lands here, the state moved
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, old)
    assert tracker.state() == before
