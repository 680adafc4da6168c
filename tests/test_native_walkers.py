"""``_native.fill_many``: several walkers filled at once on native threads,
each bit-identical to the same walker filled alone (the golden walks do not
change), across chunk boundaries and for any number of threads."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from context_discovery import _native, errors
from context_discovery.worlds import FourRooms, RoomsWorld


def rooms_walker(seed: int, world: RoomsWorld | None = None) -> _native.Walker:
    w = world or RoomsWorld()
    return _native.Walker.rooms(w.size, w.corridor_length, [list(s) for s in w.shapes],
                                list(w.room_types), w.n_objects, w.max_attempts,
                                "neighborhood", None, seed)


def grid_walker(seed: int) -> _native.Walker:
    world = FourRooms()
    return _native.Walker.grid(world.layout, world.contexts, "position", None, seed)


def buffers(n: int):
    return (np.empty(n, np.uint16), np.empty((n, 2), np.int16), np.empty(n, np.int8),
            np.empty(n, np.int32))


def alone(walker, n):
    b = buffers(n)
    walker.fill(*b)
    return b


def many(walkers, lengths, n_threads):
    bufs = [buffers(n) for n in lengths]
    _native.fill_many(walkers, *(list(x) for x in zip(*bufs, strict=True)), n_threads)
    return bufs


def digest(b) -> str:
    h = hashlib.sha256()
    for a, dt in zip(b, ("<u2", "<i2", "i1", "<i4"), strict=True):
        h.update(np.ascontiguousarray(a, dtype=dt).tobytes())
    return h.hexdigest()


def assert_same(got, want):
    for g, w in zip(got, want, strict=True):
        np.testing.assert_array_equal(g, w)


@pytest.mark.parametrize("n_threads", [1, 2, 3, 16])
def test_each_walker_equals_the_walker_alone(n_threads):
    makers = [lambda: rooms_walker(0), lambda: grid_walker(5), lambda: rooms_walker(7),
              lambda: rooms_walker(2, RoomsWorld(size=14, n_objects=3))]
    lengths = [50_000, 0, 1, 33_333]
    want = [alone(m(), n) for m, n in zip(makers, lengths, strict=True)]
    got = many([m() for m in makers], lengths, n_threads)
    for g, w in zip(got, want, strict=True):
        assert_same(g, w)


def test_chunk_boundaries_and_continuation():
    # longer than one native chunk (2**20 steps), unequal lengths; then a second call
    lengths = [(1 << 20) + 12_345, 700_000]
    want = [alone(rooms_walker(s), n + 1000) for s, n in zip((11, 12), lengths, strict=True)]
    ws = [rooms_walker(11), rooms_walker(12)]
    first = many(ws, lengths, 2)
    second = many(ws, [1000, 1000], 2)
    for f, s, w in zip(first, second, want, strict=True):
        assert_same([np.concatenate([a, b]) for a, b in zip(f, s, strict=True)], w)


def test_golden_walks_through_fill_many():
    small = RoomsWorld(size=14, n_objects=3)
    ws = [rooms_walker(2016), rooms_walker(3, small), grid_walker(1)]
    bufs = many(ws, [30_000, 20_000, 10_000], 2)
    assert digest(bufs[0]) == "ff07835bd9adb633e3fd387625a9638f9bcf2589cfc37cf1b4a5f2c56248ac99"
    assert digest(bufs[1]) == "c904ca138e9314742f318d3011ffb04281934d4110949cc2276644f360a7e146"
    assert digest(bufs[2]) == "0ae68216707c1cf935db5d5734b6f95cda542e365af73ed20869955108665f95"


def test_errors():
    w = rooms_walker(0)
    o, p, c, r = buffers(10)
    with pytest.raises(errors.InvalidParameterError, match="n_threads must be at least 1"):
        _native.fill_many([w], [o], [p], [c], [r], 0)
    with pytest.raises(errors.InvalidParameterError, match="already in use"):
        _native.fill_many([w, w], [o, o.copy()], [p, p.copy()], [c, c.copy()], [r, r.copy()], 2)
    with pytest.raises(errors.InvalidParameterError, match="positions has 0 entries"):
        _native.fill_many([w], [o], [], [c], [r], 1)
    with pytest.raises(errors.InvalidTypeError, match=r"walkers\[0\] must be a Walker"):
        _native.fill_many([1], [o], [p], [c], [r], 1)
    with pytest.raises(errors.InvalidTypeError, match=r"observations\[0\] must be a writeable"):
        _native.fill_many([w], [o.astype(np.int64)], [p], [c], [r], 1)
    with pytest.raises(errors.InvalidTypeError, match="shared"):
        _native.fill_many([w, rooms_walker(1)], [o, o], [p, p.copy()], [c, c.copy()],
                          [r, r.copy()], 2)
    with pytest.raises(errors.InvalidParameterError, match="disagree in length"):
        _native.fill_many([w], [o], [p[:5]], [c], [r], 1)
    with pytest.raises(errors.InvalidTypeError, match="must be a list"):
        _native.fill_many([w], o, [p], [c], [r], 1)
    _native.fill_many([], [], [], [], [], 2)
    # after the errors the walker still walks as a fresh one would
    assert_same(alone(w, 100), alone(rooms_walker(0), 100))
