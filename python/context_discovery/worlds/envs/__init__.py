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
    contexts = model.predict(episodes)                          # (n_steps,)

No transition is counted across episode boundaries. The default policy picks
uniformly among the valid moves when the environment reports an
``action_mask`` (the paper's policy), otherwise it samples the action space.

Giving a policy the discovered context:
:class:`context_discovery.agents.ContextObservation` wraps the
environment so that each observation also carries the context the fitted
model tracks online (:meth:`HierarchicalTransitionModel.tracker`)::

    env = ContextObservation(gym.make("context_discovery/Rooms-v0"), model)
    obs, info = env.reset(seed=0)      # {"observation": ..., "context": [context + 1]}

(``predict``: the context layer's context, or the top level's unit for a
model without one).
"""

from .environments import ACTIONS, ENV_IDS, FourRoomsEnv, GridWorldEnv, RoomsEnv
from .experience import collect_observations, valid_move_policy

__all__ = [
    "GridWorldEnv",
    "FourRoomsEnv",
    "RoomsEnv",
    "ACTIONS",
    "collect_observations",
    "valid_move_policy",
    "ENV_IDS",
]
