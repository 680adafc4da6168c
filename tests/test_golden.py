"""Pinned trajectories: a change here means the simulation contract
(docs/simulation.md) changed, which is a breaking change.

The checksums were computed once with the pure-Python reference; both the
reference and the Rust core must reproduce them.
"""

import hashlib

import numpy as np
import pytest
import reference

import context_discovery as cd
from context_discovery.worlds import FourRooms, RoomsWorld


def digest(traj) -> str:
    """sha256 of the four arrays' bytes, little-endian, in field order."""
    h = hashlib.sha256()
    for array, dtype in (
        (traj.observations, "<u2"),
        (traj.positions, "<i2"),
        (traj.context, "i1"),
        (traj.room_ids, "<i4"),
    ):
        h.update(np.ascontiguousarray(array, dtype=dtype).tobytes())
    return h.hexdigest()


CASES = {
    "rooms": (
        lambda: RoomsWorld(),
        dict(n_steps=30_000, seed=2016, observation="neighborhood"),
        "ff07835bd9adb633e3fd387625a9638f9bcf2589cfc37cf1b4a5f2c56248ac99",
    ),
    "fourrooms-position": (
        lambda: FourRooms(),
        dict(n_steps=10_000, seed=1, observation="position"),
        "0ae68216707c1cf935db5d5734b6f95cda542e365af73ed20869955108665f95",
    ),
    "small-rooms": (
        lambda: RoomsWorld(size=14, n_objects=3),
        dict(n_steps=20_000, seed=3, observation="neighborhood"),
        "c904ca138e9314742f318d3011ffb04281934d4110949cc2276644f360a7e146",
    ),
}

SIMULATORS = {"rust": cd.simulate, "reference": reference.simulate}


@pytest.mark.parametrize("impl", sorted(SIMULATORS))
@pytest.mark.parametrize("case", sorted(CASES))
def test_checksum(case, impl):
    make_world, kwargs, expected = CASES[case]
    traj = SIMULATORS[impl](make_world(), **kwargs)
    assert digest(traj) == expected


@pytest.mark.parametrize("impl", sorted(SIMULATORS))
def test_first_steps_rooms(impl):
    # From the corridor (50, 25) through the door (49, 25) into the room.
    traj = SIMULATORS[impl](RoomsWorld(), 12, seed=2016)
    assert traj.observations.tolist() == [365, 360, 320, 384, 0, 0, 448, 0, 0, 0, 0, 0]
    assert traj.positions[:3].tolist() == [[50, 25], [49, 25], [48, 25]]
    assert traj.context[0] == traj.context[1] == -1
    assert traj.context[2] in (0, 1)
    assert traj.room_ids[:12].tolist() == [0] * 12


@pytest.mark.parametrize("impl", sorted(SIMULATORS))
def test_first_steps_fourrooms(impl):
    traj = SIMULATORS[impl](FourRooms(), 12, seed=1, observation="position")
    assert traj.observations.tolist() == [73, 83, 94, 83, 84, 74, 64, 74, 75, 74, 75, 76]
