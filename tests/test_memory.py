"""The memory probe and the up-front check of requests larger than memory."""

import sys

import pytest
import reference

import context_discovery as cd
from context_discovery import memory
from context_discovery.errors import CapacityError


def test_available_memory_is_positive():
    available = memory.available_memory()
    if sys.platform.startswith("linux"):
        assert available is not None and available > 0


def test_the_environment_can_lower_the_limit(monkeypatch):
    # one probe for Python and the core: the variable lowers both
    monkeypatch.setenv("CONTEXT_DISCOVERY_MEMORY_LIMIT", "123456")
    assert memory.available_memory() == 123456
    with pytest.raises(CapacityError, match="n_steps=100000 needs 1.1 MB"):
        cd.simulate(cd.FourRooms(), 100_000)


def test_the_environment_cannot_raise_the_limit(monkeypatch):
    monkeypatch.setenv("CONTEXT_DISCOVERY_MEMORY_LIMIT", str(2**80))
    available = memory.available_memory()
    if sys.platform.startswith("linux"):
        assert available is not None and available < 2**80


def test_without_a_probe_only_impossible_sizes_are_refused(monkeypatch):
    monkeypatch.setattr(memory, "available_memory", lambda: None)
    memory.check_memory("n", 1, 10**12, "1 byte each")
    with pytest.raises(CapacityError, match="n=1 needs 9.2 EB .* than the largest allocation"):
        memory.check_memory("n", 1, 2**63, "1 byte each")


@pytest.mark.parametrize(("n_bytes", "text"), [(999, "999 bytes"), (1000, "1.0 kB"),
                                               (55 * 10**9, "55.0 GB"), (2**70, "1180.6 EB")])
def test_format_bytes(n_bytes, text):
    assert memory.format_bytes(n_bytes) == text


@pytest.mark.parametrize("simulate", [cd.simulate, reference.simulate], ids=["rust", "reference"])
def test_walk_checks_its_size_before_allocating(simulate, monkeypatch):
    monkeypatch.setattr(memory, "available_memory", lambda: 24 * 10**9)
    with pytest.raises(CapacityError, match=r"^n_steps=5000000000 needs 55\.0 GB \(11 bytes "
                                            r"per step\), more than the 24\.0 GB of memory "
                                            r"available$"):
        simulate(cd.FourRooms(), 5_000_000_000)
    monkeypatch.setattr(memory, "available_memory", lambda: 1100)
    assert len(simulate(cd.FourRooms(), 100)) == 100  # 1100 bytes: fits exactly
    with pytest.raises(CapacityError, match="n_steps=101 needs 1.1 kB"):
        simulate(cd.FourRooms(), 101)


def test_capacity_error_is_a_memory_error():
    with pytest.raises(MemoryError):
        cd.simulate(cd.FourRooms(), 2**63)
