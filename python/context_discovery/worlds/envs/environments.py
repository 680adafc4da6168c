"""The grid worlds as Gymnasium environments (registered on import as
:data:`ENV_IDS`); the rules are those of the package docstring."""

from __future__ import annotations

from typing import Any

import numpy as np

try:
    import gymnasium as gym
    from gymnasium import spaces
except ImportError as _err:  # pragma: no cover - exercised only without gymnasium
    raise ImportError(
        "context_discovery.worlds.envs needs gymnasium: pip install \"context-discovery[gym]\""
    ) from _err

from ...errors import InvalidParameterError, InvalidTypeError, WorldError
from ...validation import check_choice
from ..grids import MOVES, OBSERVATION_MODELS, FourRooms, GridWorld, neighborhood_codes
from ..rooms import RoomsWorld
from ..simulation import check_start

__all__ = ["GridWorldEnv", "FourRoomsEnv", "RoomsEnv", "ACTIONS", "ENV_IDS"]

#: (row, column) offset of each action: 0 up, 1 down, 2 left, 3 right (the walk's moves).
ACTIONS: tuple[tuple[int, int], ...] = MOVES

#: The ids registered on import.
ENV_IDS: tuple[str, ...] = ("context_discovery/FourRooms-v0", "context_discovery/Rooms-v0")


class _GridEnvBase(gym.Env):
    """Shared stepping, observation and rendering of the grid environments.

    Subclasses set ``_layout`` (bool, True = occupied), ``_contexts`` (int8),
    ``_pos`` and ``_room_id`` and implement :meth:`_on_move`.
    """

    metadata: dict[str, Any] = {"render_modes": ["ansi", "rgb_array"], "render_fps": 10}

    #: Pixels per cell in ``rgb_array`` renders.
    CELL_PIXELS = 8

    def __init__(self, observation: str, render_mode: str | None) -> None:
        self.observation = check_choice("observation", observation, OBSERVATION_MODELS)
        if render_mode is not None:
            check_choice("render_mode", render_mode, self.metadata["render_modes"])
        self.render_mode = render_mode
        self.action_space = spaces.Discrete(4)
        self._layout: np.ndarray = np.zeros((3, 3), dtype=bool)
        self._contexts: np.ndarray = np.zeros((3, 3), dtype=np.int8)
        self._codes: np.ndarray = np.zeros((3, 3), dtype=np.int64)
        self._pos: tuple[int, int] = (1, 1)
        self._room_id = 0

    # -- subclass hooks -------------------------------------------------
    def _position_id(self, r: int, c: int) -> int:
        raise NotImplementedError

    def _on_move(self, old: tuple[int, int], new: tuple[int, int]) -> None:
        """Called after every step that changed the position."""

    # -- shared -----------------------------------------------------------
    def _set_layout(self, layout: np.ndarray, contexts: np.ndarray) -> None:
        self._layout = layout
        self._contexts = contexts
        self._codes = neighborhood_codes(layout)

    def _obs(self) -> np.int64:
        r, c = self._pos
        if self.observation == "neighborhood":
            return np.int64(self._codes[r, c])
        return np.int64(self._position_id(r, c))

    def _action_mask(self) -> np.ndarray:
        r, c = self._pos
        return np.array([not self._layout[r + dr, c + dc] for dr, dc in ACTIONS], dtype=np.int8)

    def _info(self) -> dict[str, Any]:
        r, c = self._pos
        return {
            "position": (r, c),
            "context": int(self._contexts[r, c]),
            "room_id": int(self._room_id),
            "action_mask": self._action_mask(),
        }

    def step(self, action: Any) -> tuple[np.int64, float, bool, bool, dict[str, Any]]:
        """Move one cell (or stay, when the target is occupied).

        Returns
        -------
        observation, reward (0.0), terminated (False), truncated (False), info
        """
        if not self.action_space.contains(action):
            raise InvalidParameterError(
                f"action must be 0 (up), 1 (down), 2 (left) or 3 (right), got {action!r}"
            )
        dr, dc = ACTIONS[int(action)]
        r, c = self._pos
        nr, nc = r + dr, c + dc
        if not self._layout[nr, nc]:
            self._pos = (nr, nc)
            self._on_move((r, c), (nr, nc))
        return self._obs(), 0.0, False, False, self._info()

    def render(self) -> str | np.ndarray | None:
        """``"ansi"``: the map as text (``#`` occupied, ``.`` free, ``R`` the
        robot); ``"rgb_array"``: a uint8 image, :attr:`CELL_PIXELS` per cell."""
        if self.render_mode is None:
            return None
        r, c = self._pos
        if self.render_mode == "ansi":
            rows = []
            for i, row in enumerate(self._layout):
                chars = ["#" if v else "." for v in row]
                if i == r:
                    chars[c] = "R"
                rows.append("".join(chars))
            return "\n".join(rows) + "\n"
        img = np.where(self._layout[..., None], 40, 235).astype(np.uint8).repeat(3, axis=2)
        img[r, c] = (220, 40, 40)
        k = self.CELL_PIXELS
        return img.repeat(k, axis=0).repeat(k, axis=1)


class GridWorldEnv(_GridEnvBase):
    """Any static :class:`~context_discovery.worlds.GridWorld` as an environment.

    Parameters
    ----------
    world : GridWorld
        The map (and its true contexts, reported in ``info``).
    observation : {"neighborhood", "position"}, default "neighborhood"
        ``Discrete(512)`` occupancy codes, or ``Discrete(n_free)`` cell ranks.
    start : (row, column), optional
        A fixed free start cell; by default each reset draws a free cell
        uniformly. ``reset(options={"start": (r, c)})`` overrides it once.
    render_mode : {"ansi", "rgb_array"}, optional
    """

    def __init__(
        self,
        world: GridWorld,
        observation: str = "neighborhood",
        start: tuple[int, int] | None = None,
        render_mode: str | None = None,
    ) -> None:
        if not isinstance(world, GridWorld):
            raise InvalidTypeError(f"world must be a GridWorld, got {type(world).__name__}")
        super().__init__(observation, render_mode)
        self.world = world
        self._free = world.free_cells
        self._rank = np.full(world.shape, -1, dtype=np.int64)
        self._rank[self._free[:, 0], self._free[:, 1]] = np.arange(self._free.shape[0])
        self.start = None if start is None else self._check_start(start)
        n = 512 if self.observation == "neighborhood" else int(self._free.shape[0])
        self.observation_space = spaces.Discrete(n)
        self._set_layout(np.asarray(world.layout), np.asarray(world.contexts))
        self._pos = (int(self._free[0, 0]), int(self._free[0, 1]))

    def _check_start(self, start: object) -> tuple[int, int]:
        cell = check_start(start)
        if cell is None:
            raise InvalidTypeError("start must be a (row, column) pair of integers, got None")
        r, c = cell
        h, w = self.world.shape
        if not (0 <= r < h and 0 <= c < w) or self.world.layout[r, c]:
            raise WorldError(f"start (row {r}, column {c}) is not a free cell of the map")
        return cell

    def _position_id(self, r: int, c: int) -> int:
        return int(self._rank[r, c])

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.int64, dict[str, Any]]:
        """Put the robot on its start cell (drawn uniformly unless fixed)."""
        super().reset(seed=seed)
        start = (options or {}).get("start", self.start)
        if start is not None:
            self._pos = self._check_start(start)
        else:
            i = int(self.np_random.integers(self._free.shape[0]))
            self._pos = (int(self._free[i, 0]), int(self._free[i, 1]))
        return self._obs(), self._info()


class FourRoomsEnv(GridWorldEnv):
    """The four-room world (:class:`~context_discovery.worlds.FourRooms`);
    ``info["context"]`` is the room (0-3, -1 in the four hallway cells)."""

    def __init__(
        self,
        observation: str = "neighborhood",
        start: tuple[int, int] | None = None,
        render_mode: str | None = None,
    ) -> None:
        super().__init__(FourRooms(), observation=observation, start=start,
                         render_mode=render_mode)


class RoomsEnv(_GridEnvBase):
    """The paper's rooms world (:class:`~context_discovery.worlds.RoomsWorld`).

    The robot starts each episode in the first corridor cell below the door
    of a freshly generated room (room id 0). Whenever it steps from the door
    into the corridor, a new room is generated (its type uniformly, its
    objects placed as in ``docs/simulation.md``) and the room id increases.
    ``info["context"]`` is the room type (0 y-room, 1 s-room with the default
    object sets) inside the room, -1 on the door and in the corridor.

    Parameters
    ----------
    world : RoomsWorld, optional
        Room size, corridor, object sets; default ``RoomsWorld()``.
    observation : {"neighborhood", "position"}, default "neighborhood"
        ``Discrete(512)`` occupancy codes, or ``Discrete(H * W)`` cell indices.
    render_mode : {"ansi", "rgb_array"}, optional
    """

    def __init__(
        self,
        world: RoomsWorld | None = None,
        observation: str = "neighborhood",
        render_mode: str | None = None,
    ) -> None:
        if world is None:
            world = RoomsWorld()
        if not isinstance(world, RoomsWorld):
            raise InvalidTypeError(f"world must be a RoomsWorld, got {type(world).__name__}")
        super().__init__(observation, render_mode)
        self.world = world
        h, w = world.shape
        self.observation_space = spaces.Discrete(512 if self.observation == "neighborhood"
                                                 else h * w)
        self._door = world.door
        self._corridor = world.default_start
        self._room_type = 0
        self._new_room()
        self._pos = self._corridor

    @property
    def room_type(self) -> int:
        """The type of the current room (index into ``world.room_types``)."""
        return self._room_type

    def _new_room(self) -> None:
        w = self.world
        room_type = int(self.np_random.integers(len(w.room_types)))
        seed = int(self.np_random.integers(0, 2**64, dtype=np.uint64))
        layout = w.furnished_layout(room_type, seed)
        self._room_type = room_type
        self._set_layout(np.asarray(layout, dtype=bool), w.base_contexts(room_type))

    def _position_id(self, r: int, c: int) -> int:
        return r * self.world.size + c

    def _on_move(self, old: tuple[int, int], new: tuple[int, int]) -> None:
        if old == self._door and new == self._corridor:
            self._room_id += 1
            self._new_room()

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.int64, dict[str, Any]]:
        """Generate a first room (id 0) and put the robot below its door."""
        super().reset(seed=seed)
        self._room_id = 0
        self._new_room()
        self._pos = self._corridor
        return self._obs(), self._info()


def _register() -> None:
    registry = gym.envs.registration.registry
    specs = (
        ("context_discovery/FourRooms-v0", "context_discovery.worlds.envs:FourRoomsEnv", 1_000),
        ("context_discovery/Rooms-v0", "context_discovery.worlds.envs:RoomsEnv", 10_000),
    )
    for env_id, entry_point, steps in specs:
        if env_id not in registry:
            gym.register(id=env_id, entry_point=entry_point, max_episode_steps=steps)


_register()
