"""Type stubs of the Rust core (``rust/bindings.rs``). Use the Python API in
``context_discovery.simulation`` and ``context_discovery.counting``; these are
its building blocks. Errors are the classes of ``context_discovery.errors``."""

from typing import ClassVar, final

import numpy as np
import numpy.typing as npt

__all__ = [
    "MAX_SIDE",
    "Tracker",
    "Walker",
    "__version__",
    "context_expected_counts",
    "context_filter",
    "context_posteriors",
    "fill_many",
    "generate_room",
    "kmeans_run",
    "lookup_transitions",
    "memory_limit",
    "next_level",
    "node_occurrences",
    "node_weights",
    "pair_unit_counts",
    "propagate_labels",
    "rng_first_values",
    "run_length",
    "transition_counts",
    "transform_levels",
    "transitions",
    "validate_grid",
    "validate_rooms",
]
__version__: str
MAX_SIDE: int

@final
class Walker:
    """A random walk in a world; ``fill`` writes the next steps into arrays."""

    @staticmethod
    def grid(
        layout: npt.NDArray[np.bool_],
        contexts: npt.NDArray[np.int8],
        observation: str,
        start: tuple[int, int] | None,
        seed: int,
    ) -> Walker: ...
    @staticmethod
    def rooms(
        size: int,
        corridor_length: int,
        object_sets: list[list[npt.NDArray[np.bool_]]],
        type_names: list[str],
        n_objects: int,
        max_attempts: int,
        observation: str,
        start: tuple[int, int] | None,
        seed: int,
    ) -> Walker: ...
    def fill(
        self,
        observations: npt.NDArray[np.uint16],
        positions: npt.NDArray[np.int16],
        context: npt.NDArray[np.int8],
        room_ids: npt.NDArray[np.int32],
    ) -> None: ...
    def position(self) -> tuple[int, int]: ...

@final
class Tracker:
    """A fitted model's level chain, and its context layer's filter if it has
    one, fed one step or one chunk at a time."""

    state_version: ClassVar[int]
    def __new__(
        cls,
        pairs: list[npt.NDArray[np.int64]],
        units: list[npt.NDArray[np.int64]],
        collapse: bool,
        dtype: str,
        context: tuple[int, npt.NDArray[np.float64], npt.NDArray[np.float64],
                       npt.NDArray[np.float64]] | None = None,
    ) -> Tracker: ...
    @property
    def n_levels(self) -> int: ...
    @property
    def context(self) -> int | None: ...
    def update(self, observation: int | np.integer) -> npt.NDArray[np.signedinteger]: ...
    def update_many(
        self, observations: npt.NDArray[np.integer]
    ) -> tuple[npt.NDArray[np.signedinteger], npt.NDArray[np.signedinteger] | None]: ...
    def reset(self) -> None: ...
    def state(self) -> bytes: ...
    def set_state(self, state: bytes) -> None: ...

def validate_grid(layout: npt.NDArray[np.bool_], contexts: npt.NDArray[np.int8]) -> None: ...
def validate_rooms(
    size: int,
    corridor_length: int,
    object_sets: list[list[npt.NDArray[np.bool_]]],
    type_names: list[str],
    n_objects: int,
    max_attempts: int,
) -> None: ...
def generate_room(
    size: int,
    corridor_length: int,
    object_sets: list[list[npt.NDArray[np.bool_]]],
    type_names: list[str],
    n_objects: int,
    max_attempts: int,
    room_type: int,
    seed: int,
) -> npt.NDArray[np.bool_]: ...
def rng_first_values(seed: int, n: int) -> npt.NDArray[np.uint64]: ...
def memory_limit() -> int | None: ...
def transitions(
    seq: npt.NDArray[np.integer], starts: npt.NDArray[np.bool_] | None = None
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]: ...
def lookup_transitions(
    seq: npt.NDArray[np.integer],
    pairs: npt.NDArray[np.int64],
    starts: npt.NDArray[np.bool_] | None = None,
) -> npt.NDArray[np.int64]: ...
def transition_counts(
    nodes: npt.NDArray[np.int64], n_nodes: int
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64], npt.NDArray[np.int64]]: ...
def pair_unit_counts(
    pairs: npt.NDArray[np.int64], units: npt.NDArray[np.integer], n_pairs: int, n_units: int
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]: ...
def run_length(
    seq: npt.NDArray[np.integer], starts: npt.NDArray[np.bool_] | None = None
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]: ...
def kmeans_run(
    x: npt.NDArray[np.float64],
    weights: npt.NDArray[np.float64],
    k: int,
    first: int,
    uniforms: npt.NDArray[np.float64],
    trials: int,
    max_iter: int,
    tol: float,
) -> tuple[npt.NDArray[np.int64], float]: ...
def node_occurrences(nodes: npt.NDArray[np.int64], n_nodes: int) -> npt.NDArray[np.int64]: ...
def node_weights(
    nodes: npt.NDArray[np.int64], weights: npt.NDArray[np.float64], n_nodes: int
) -> npt.NDArray[np.float64]: ...
def propagate_labels(
    indptr: npt.NDArray[np.int32] | npt.NDArray[np.int64],
    indices: npt.NDArray[np.int32] | npt.NDArray[np.int64],
    data: npt.NDArray[np.float64],
    labels: npt.NDArray[np.int64],
) -> npt.NDArray[np.int64]: ...
def transform_levels(
    seq: npt.NDArray[np.integer],
    starts: npt.NDArray[np.bool_] | None,
    pairs: list[npt.NDArray[np.int64]],
    units: list[npt.NDArray[np.int64]],
    collapse: bool,
    levels: list[int],
    dtype: str,
) -> npt.NDArray[np.signedinteger]: ...
def next_level(
    nodes: npt.NDArray[np.int64],
    starts: npt.NDArray[np.bool_],
    durations: npt.NDArray[np.float64] | None,
    units: npt.NDArray[np.int64],
    collapse: bool,
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.bool_], npt.NDArray[np.float64]]: ...
def fill_many(
    walkers: list[Walker],
    observations: list[npt.NDArray[np.uint16]],
    positions: list[npt.NDArray[np.int16]],
    context: list[npt.NDArray[np.int8]],
    room_ids: list[npt.NDArray[np.int32]],
    n_threads: int,
) -> None: ...
def context_expected_counts(
    previous: npt.NDArray[np.int64],
    units: npt.NDArray[np.int64],
    starts: npt.NDArray[np.bool_],
    emission: npt.NDArray[np.float64],
    transmat: npt.NDArray[np.float64],
    start: npt.NDArray[np.float64],
) -> tuple[
    npt.NDArray[np.float64],
    npt.NDArray[np.float64],
    npt.NDArray[np.float64],
    npt.NDArray[np.float64],
    float,
]: ...
def context_filter(
    previous: npt.NDArray[np.int64],
    units: npt.NDArray[np.int64],
    starts: npt.NDArray[np.bool_],
    emission: npt.NDArray[np.float64],
    transmat: npt.NDArray[np.float64],
    start: npt.NDArray[np.float64],
    prior: npt.NDArray[np.float64] | None = None,
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.float64]]: ...
def context_posteriors(
    previous: npt.NDArray[np.int64],
    units: npt.NDArray[np.int64],
    starts: npt.NDArray[np.bool_],
    emission: npt.NDArray[np.float64],
    transmat: npt.NDArray[np.float64],
    start: npt.NDArray[np.float64],
) -> npt.NDArray[np.float64]: ...
