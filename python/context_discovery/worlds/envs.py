"""The worlds as Gymnasium environments, so that any policy can explore them,
and a way to fit the model on what any discrete-observation environment shows.

Importing this module registers

* ``context_discovery/FourRooms-v0``: :class:`FourRoomsEnv` (episodes of
  1,000 steps),
* ``context_discovery/Rooms-v0``: :class:`RoomsEnv`, the paper's y-room /
  s-room world (episodes of 10,000 steps),

so that ``gymnasium.make("context_discovery/Rooms-v0")`` works after
``import context_discovery.worlds.envs`` (or, without the import,
``gymnasium.make("context_discovery.worlds.envs:context_discovery/Rooms-v0")``).
Both accept ``observation="position"`` or ``"neighborhood"`` as keyword
arguments of ``make``, and ``max_episode_steps`` can be changed (``None``
removes the limit: the worlds themselves never end).

Dynamics, shared by every environment here:

* actions ``Discrete(4)``: 0 up, 1 down, 2 left, 3 right; a move into an
  occupied cell (wall or object) leaves the robot where it is;
* observations: ``"neighborhood"`` is ``Discrete(512)``, the 3x3 occupancy
  code of ``docs/simulation.md`` (bit ``i = 3 * (dr + 1) + (dc + 1)`` set when
  cell ``(r + dr, c + dc)`` is occupied); ``"position"`` is ``Discrete(n)``,
  the rank of the free cell in row-major order in a :class:`GridWorldEnv`
  (``n`` free cells) and the cell index ``r * W + c`` in :class:`RoomsEnv`
  (``n = H * W``), as in :func:`context_discovery.simulate`;
* reward 0 at every step and never ``terminated`` (the paper's robot has no
  task: add a reward with a wrapper); episodes end only by the time limit;
* ``info``: ``position`` (row, column), ``context`` (the true context, -1 in
  hallways, doors and corridors), ``room_id`` (the room instance) and
  ``action_mask`` (int8, 1 for the moves into a free cell).

Randomness comes from the environment's ``np_random`` (seeded by
``reset(seed=...)``): the start cell of a :class:`GridWorldEnv`, and the type
and object placement of each room of :class:`RoomsEnv`. A room is furnished by
the same native routine as the simulator (``generate_room``), so its objects
follow exactly the rules of ``docs/simulation.md``; but the draws are not
those of :func:`context_discovery.simulate`, so an environment does not
reproduce a simulator walk draw for draw. Use ``simulate`` for the paper's
experiments (it is also some hundred times faster) and the environments to
try other policies.

Fitting the model on any environment with discrete observations
(``Discrete``, ``MultiBinary`` or ``MultiDiscrete``)::

    import gymnasium as gym
    import context_discovery as cd
    from context_discovery.worlds.envs import collect_observations

    env = gym.make("context_discovery/Rooms-v0")
    episodes = collect_observations(env, 1_000_000, seed=0)   # list of arrays
    model = cd.HierarchicalTransitionModel().fit(episodes)      # one per episode
    units = model.transform(episodes)                           # (n_levels, n_steps)

No transition is counted across episode boundaries. The default policy picks
uniformly among the valid moves when the environment reports an
``action_mask`` (the paper's policy), otherwise it samples the action space.

Giving a policy the discovered context: :class:`ContextObservation` wraps the
environment so that each observation also carries the units the fitted model
tracks online (:meth:`HierarchicalTransitionModel.tracker`)::

    env = ContextObservation(gym.make("context_discovery/Rooms-v0"), model)
    obs, info = env.reset(seed=0)      # {"observation": ..., "context": [top unit + 1]}
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

try:
    import gymnasium as gym
    from gymnasium import spaces
except ImportError as _err:  # pragma: no cover - exercised only without gymnasium
    raise ImportError(
        "context_discovery.worlds.envs needs gymnasium: pip install \"context-discovery[gym]\""
    ) from _err

from ..errors import InvalidParameterError, InvalidTypeError, WorldError
from ..learning.hierarchy import HierarchicalTransitionModel
from ..validation import check_bool, check_choice, check_int, check_int_tuple, check_seed
from .grids import OBSERVATION_MODELS, FourRooms, GridWorld, neighborhood_codes
from .rooms import RoomsWorld
from .simulation import check_start

__all__ = [
    "GridWorldEnv",
    "FourRoomsEnv",
    "RoomsEnv",
    "ContextObservation",
    "ACTIONS",
    "collect_observations",
    "fit_on_env",
    "valid_move_policy",
    "ENV_IDS",
]

#: (row, column) offset of each action: 0 up, 1 down, 2 left, 3 right.
ACTIONS: tuple[tuple[int, int], ...] = ((-1, 0), (1, 0), (0, -1), (0, 1))

#: The ids registered on import.
ENV_IDS: tuple[str, ...] = ("context_discovery/FourRooms-v0", "context_discovery/Rooms-v0")

Policy = Callable[[Any, dict[str, Any]], Any]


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


# ----------------------------------------------------------------- collecting
def valid_move_policy(rng: np.random.Generator, action_space: spaces.Space) -> Policy:
    """The paper's exploration policy: uniformly one of the valid moves given
    by ``info["action_mask"]``; without a mask, a uniform sample of
    ``action_space`` (drawn from ``rng``)."""

    def policy(observation: Any, info: dict[str, Any]) -> Any:
        mask = info.get("action_mask")
        if mask is not None:
            valid = np.flatnonzero(np.asarray(mask))
            if valid.size:
                return int(valid[rng.integers(valid.size)])
        if isinstance(action_space, spaces.Discrete):
            return int(action_space.start + rng.integers(action_space.n))
        return action_space.sample()

    return policy


def _encoder(space: spaces.Space) -> Callable[[Any], int]:
    """Map an observation of a discrete space to one non-negative integer."""
    if isinstance(space, spaces.Discrete):
        start = int(space.start)
        return lambda obs: int(obs) - start
    if isinstance(space, spaces.MultiBinary):
        n = int(np.prod(space.shape))
        if n > 62:
            raise InvalidParameterError(
                f"MultiBinary({space.shape}) has too many bits to encode ({n} > 62)"
            )
        weights = 1 << np.arange(n, dtype=np.int64)
        return lambda obs: int(np.asarray(obs, dtype=np.int64).ravel() @ weights)
    if isinstance(space, spaces.MultiDiscrete):
        nvec = np.asarray(space.nvec, dtype=np.int64).ravel()
        offsets = np.asarray(getattr(space, "start", np.zeros_like(nvec)), dtype=np.int64).ravel()
        if float(np.prod(nvec.astype(np.float64))) >= 2**62:
            raise InvalidParameterError(
                f"MultiDiscrete({space.nvec}) has too many values to encode"
            )
        return lambda obs: int(
            np.ravel_multi_index(tuple(np.asarray(obs, dtype=np.int64).ravel() - offsets),
                                 tuple(nvec))
        )
    raise InvalidTypeError(
        f"observations must be discrete (Discrete, MultiBinary or MultiDiscrete), got "
        f"{type(space).__name__}; discretise them first, e.g. with a wrapper"
    )


def collect_observations(
    env: gym.Env,
    n_steps: int,
    policy: Policy | None = None,
    seed: int = 0,
    *,
    return_infos: bool = False,
) -> list[np.ndarray] | tuple[list[np.ndarray], list[dict[str, np.ndarray]]]:
    """Run a policy in an environment and record its observations, one array
    per episode, ready for :meth:`HierarchicalTransitionModel.fit`.

    Parameters
    ----------
    env : gymnasium.Env
        Any environment whose observation space is ``Discrete``,
        ``MultiBinary`` or ``MultiDiscrete`` (the last two are encoded into
        one integer per observation: binary digits, or a mixed-radix index).
    n_steps : int
        Observations to record in all (the first observation of each episode,
        from ``reset``, counts as one).
    policy : callable(observation, info) -> action, optional
        Default: :func:`valid_move_policy` (uniform over the valid moves when
        ``info`` has an ``action_mask``, uniform over the action space
        otherwise), seeded by ``seed``.
    seed : int, default 0
        Seeds the first ``reset`` (later episodes continue the environment's
        generator) and the default policy.
    return_infos : bool, default False
        Also return, per episode, the ``info`` entries that are numbers or
        small arrays (for this package's environments: ``position``,
        ``context``, ``room_id``), stacked into arrays aligned with the
        observations.

    Returns
    -------
    episodes : list of ndarray of int64
        Observations of each episode, in order. An episode ends when the
        environment terminates or truncates it, or when ``n_steps`` is reached.
    infos : list of dict of str to ndarray
        Only with ``return_infos``.
    """
    n_steps = check_int("n_steps", n_steps, 1)
    seed = check_seed(seed)
    if policy is not None and not callable(policy):
        raise InvalidTypeError(f"policy must be a callable (observation, info) -> action or "
                               f"None, got {type(policy).__name__}")
    return_infos = check_bool("return_infos", return_infos)
    encode = _encoder(env.observation_space)
    if policy is None:
        policy = valid_move_policy(np.random.default_rng(seed), env.action_space)
    env.action_space.seed(seed)
    episodes: list[np.ndarray] = []
    infos: list[dict[str, np.ndarray]] = []
    current: list[int] = []
    current_info: list[dict[str, Any]] = []

    def record(obs: Any, info: dict[str, Any]) -> None:
        current.append(encode(obs))
        if return_infos:
            current_info.append(info)

    def close_episode() -> None:
        episodes.append(np.asarray(current, dtype=np.int64))
        if return_infos:
            infos.append(_stack_infos(current_info))
        current.clear()
        current_info.clear()

    obs, info = env.reset(seed=seed)
    record(obs, info)
    total = 1
    while total < n_steps:
        obs, _reward, terminated, truncated, info = env.step(policy(obs, info))
        record(obs, info)
        total += 1
        if (terminated or truncated) and total < n_steps:
            close_episode()
            obs, info = env.reset()
            record(obs, info)
            total += 1
    close_episode()
    if return_infos:
        return episodes, infos
    return episodes


def _stack_infos(items: Sequence[dict[str, Any]]) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    if not items:
        return out
    for key in items[0]:
        if key == "action_mask":
            continue
        try:
            arr = np.asarray([it[key] for it in items])
        except (KeyError, ValueError):
            continue
        if arr.dtype != object:
            out[key] = arr
    return out


def fit_on_env(
    env: gym.Env,
    n_steps: int,
    model: Any = None,
    policy: Policy | None = None,
    seed: int = 0,
) -> Any:
    """Collect ``n_steps`` observations with :func:`collect_observations` and
    fit a model on them.

    Parameters
    ----------
    env, n_steps, policy, seed
        As for :func:`collect_observations`.
    model : HierarchicalTransitionModel, optional
        The (unfitted) estimator; default ``HierarchicalTransitionModel()``.
        A schedule of fewer levels (e.g. ``n_clusters=(30, 30, 2)``) suits
        short collections.

    Returns
    -------
    The fitted model.
    """
    if model is None:
        model = HierarchicalTransitionModel()
    return model.fit(collect_observations(env, n_steps, policy=policy, seed=seed))


class ContextObservation(gym.Wrapper):
    """Add the context the model tracks to each observation of ``env``.

    The observation becomes ``{"observation": obs, "context": units}``, a
    ``Dict`` space whose ``"context"`` is ``MultiDiscrete([n_units + 1, ...])``
    over the chosen levels: the level's active unit plus one, 0 while the
    level has no unit yet in the episode (a unit of -1 in ``transform``).
    Observations are encoded into the model's symbols as
    :func:`collect_observations` encodes them, each ``reset`` starts a new
    episode of the tracker, so the context at each step is exactly
    ``model.transform(episodes)`` of the episodes seen so far.

    Parameters
    ----------
    env : gymnasium.Env
        An environment with a ``Discrete``, ``MultiBinary`` or
        ``MultiDiscrete`` observation space (that the model was fitted on).
    model : HierarchicalTransitionModel
        A fitted model.
    levels : sequence of int, default (-1,)
        The levels to add, in this order (negative values count from the
        top: ``(-1,)`` is the top level only).
    """

    def __init__(self, env: gym.Env, model: HierarchicalTransitionModel,
                 levels: Sequence[int] = (-1,)) -> None:
        if not isinstance(model, HierarchicalTransitionModel):
            raise InvalidTypeError(f"model must be a HierarchicalTransitionModel, got "
                                   f"{type(model).__name__}")
        super().__init__(env)
        self._encode = _encoder(env.observation_space)
        self._tracker = model.tracker()
        n = model.n_levels_
        self._levels = np.array(check_int_tuple("levels", levels, low=-n, high=n - 1),
                                dtype=np.intp)
        n_units = [model.levels_[lv].n_units + 1 for lv in self._levels]
        self.observation_space = spaces.Dict({
            "observation": env.observation_space,
            "context": spaces.MultiDiscrete(n_units, dtype=np.int64),
        })

    def _with_context(self, obs: Any) -> dict[str, Any]:
        units = self._tracker.update(self._encode(obs))
        return {"observation": obs, "context": units[self._levels].astype(np.int64) + 1}

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[dict[str, Any], dict[str, Any]]:
        """Reset the environment and start a new episode of the tracker."""
        obs, info = self.env.reset(seed=seed, options=options)
        self._tracker.reset()
        return self._with_context(obs), info

    def step(self, action: Any) -> tuple[dict[str, Any], Any, bool, bool, dict[str, Any]]:
        """Step the environment and the tracker."""
        obs, reward, terminated, truncated, info = self.env.step(action)
        return self._with_context(obs), reward, terminated, truncated, info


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
