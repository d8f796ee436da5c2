"""The PettingZoo parallel env of swarmzoo (`swarmzoo.envs.uav_swarm_v1`)."""

from __future__ import annotations

import dataclasses
import math
from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv
from swarmzoo.envs.batch_world import WorldView
from swarmzoo.envs.brief import MissionBrief
from swarmzoo.envs.config import ScenarioConfig
from swarmzoo.envs.events import EVENT_NAMES
from swarmzoo.envs.observation_layout import ObsLayout
from swarmzoo.envs.scenario_registry import load_scenario
from swarmzoo.envs.swarm_core import STATE_PER_DRONE as _STATE_PER_DRONE
from swarmzoo.envs.swarm_core import SwarmCore

_NO_EVENTS = dict.fromkeys(EVENT_NAMES, 0)


def state_layout(n_agents: int) -> dict[str, slice]:
    """Named slices of the global state vector of an ``n_agents`` swarm (`UavSwarmEnv.state`).

    ``drones`` is ``n_agents`` rows of pos(3), yaw(1), vel(3), flight_state(4), flattened.
    """
    d = n_agents * _STATE_PER_DRONE
    out = {
        "drones": slice(0, d),
        "elapsed_frac": slice(d, d + 1),
        "coverage": slice(d + 1, d + 2),
        "target_found": slice(d + 2, d + 3),
        "target_present": slice(d + 3, d + 4),
        "target_xyz": slice(d + 4, d + 7),
    }
    return _StateLayout(out, d + 7)


class _StateLayout(dict):
    """A dict of named slices with the vector's ``size``."""

    def __init__(self, slices: dict[str, slice], size: int) -> None:
        super().__init__(slices)
        self.size = size


class UavSwarmEnv(ParallelEnv):
    """UAV swarm mission env (PettingZoo ``ParallelEnv``), ``uav_swarm_v1``.

    A swarm of Parrot AR.Drone 2.0-like quadrotors flies a rectangular zone ``[0, W] x [0, H]``
    with vertical cylindrical obstacles, on a *Find Target* or *Explore* mission (Sampedro et
    al. 2016, Table I). Physics: pymunk (see `swarmzoo.envs.world`); sensors: lidar, forward
    camera (target detection, coverage map) and nearest teammates (`swarmzoo.envs.sensors`).

    **Arguments** — ``parallel_env(scenario="explore_20x30", render_mode=None, **overrides)``:
    ``scenario`` is a registered id (`swarmzoo.envs.list_scenarios()`), a YAML path or a
    `ScenarioConfig`; ``overrides`` are flat keys of `ScenarioConfig`/`EnvConfig`, e.g.
    ``n_agents=3, collision_mode="penalty", mode="2d", max_steps=500, faults=[...]``. Unknown
    keys and impossible values raise ValueError. ``render_mode``: None, ``"rgb_array"`` (`render`
    returns a frame) or ``"human"`` (a pygame window, drawn at every reset and step).

    **Agents**: ``uav_0 ... uav_{N-1}``; a crashed or failed agent terminates and leaves
    ``env.agents``; success terminates all; the step limit truncates all.

    **Action space**: ``Box(-1, 1, (4,), float32)`` = normalised world-frame
    ``[vx, vy, vz, yaw_rate]`` scaled by ``max_speed`` (1 m/s), ``max_vz`` (0.7 m/s),
    ``max_yaw_rate`` (pi/2 rad/s); in ``mode="2d"`` ``(3,)`` = ``[vx, vy, yaw_rate]``. The
    horizontal command's norm is clipped to ``max_speed`` and tracked with ``max_accel``
    (2 m/s^2). Each action is a real numpy array (int or float dtype, or an ``__array__`` object
    such as a CPU tensor) or a list/tuple of real numbers; out-of-range finite values are
    clipped to [-1, 1]; strings (numeric ones too), bools, complex numbers, other objects, ints
    beyond the float range, NaN/inf, a wrong shape, a missing action of a live agent or an
    unknown agent name raise ValueError naming the agent; ``actions`` that is not a dict raises
    TypeError. Actions for agents that already terminated are ignored, so
    a policy may act on the last observation dict it was given. A landed drone takes off when
    commanded vz > 0 and ignores the other components; a flying drone lands when it reaches
    z = 0 with horizontal speed <= ``land_speed`` (0.2 m/s).

    **Observation space**: ``Box(float32)`` per agent of *onboard* quantities only, layout
    `ObsLayout` (``env.obs_layout``, also ``brief.obs_layout``): pos(3), yaw(1), vel(3),
    yaw_rate(1), flight_state one-hot(4: landed, flying, crashed, failed), lidar(16 ranges, m,
    against obstacles, walls and flying drones), teammates(4 x 3: dx, dy, dz, valid of the
    nearest alive (landed or flying) drones within ``lidar_range``: a proximity sensor; farther
    ones are not reported), target(4: visible, dx, dy, dz:
    what the camera sees this step), elapsed(1: s since the start, the drone's clock). SI
    units, world frame. Team knowledge (coverage, who found the target) is not observed: it
    travels through the planners' channel. Bounds: pos in ``[0, W] x [0, H] x [0,
    max_altitude]`` (the largest drawable zone for ``random``), yaw in [-pi, pi], vel within
    2 x ``max_speed`` / ``max_vz``, lidar in ``[0, lidar_range]``, relative offsets within the
    zone's extent, flags in [0, 1], elapsed in ``[0, max_steps * dt]``; values are clipped to
    them.

    Observation fields, in order (`ObsLayout`; ``K`` = ``lidar_rays``, 16 by default; ``M`` =
    ``n_teammates``, 3 by default, giving 45 values; ``W x H`` the zone, ``z_max`` =
    ``max_altitude`` (3 m), ``T = max_steps * dt``):

    ================  ======  =====  =============================================================
    field             size    units  range
    ================  ======  =====  =============================================================
    ``pos``           3       m      x in [0, W], y in [0, H], z in [0, z_max]
    ``yaw``           1       rad    [-pi, pi]; 0 = +x, counter-clockwise
    ``vel``           3       m/s    vx, vy in +-2 ``max_speed`` (+-2); vz in +-2 ``max_vz`` (+-1.4)
    ``yaw_rate``      1       rad/s  +- ``max_yaw_rate`` (+-pi/2)
    ``flight_state``  4       --     one-hot {0, 1}: landed, flying, crashed, failed
    ``lidar``         K       m      [0, ``lidar_range``] (4 m); ``lidar_range`` = no hit
    ``teammates``     4 x M   m, --  per nearest teammate dx in +-W, dy in +-H, dz in +-z_max,
                                     valid {0, 1}; zero rows when fewer are within range
    ``target``        4       --, m  visible {0, 1}, dx in +-W, dy in +-H, dz in +-z_max
                                     (zeros when the camera does not see it this step)
    ``elapsed``       1       s      [0, T]
    ================  ======  =====  =============================================================

    **Global state** (``state()``, ``state_space``; for centralised training only, e.g. a MAPPO
    critic, never for a policy acting in evaluation): per drone (all ``possible_agents``, in
    order) pos(3), yaw(1), vel(3), flight_state one-hot(4); then elapsed fraction
    ``t / (max_steps dt)``, team coverage fraction, target found (0/1), target present (0/1),
    target x, y, z (zeros without a target). Layout: `state_layout`. Drones start landed on
    their takeoff points facing +y (yaw pi/2); in 2D mode flying at ``cruise_altitude``.

    **Rewards** (`swarmzoo.envs.rewards`, weights ``rewards=RewardWeights(...)``): team term
    ``10 x new coverage fraction + 10 on first detection + 10 on success``; individual
    ``+1`` landing where the mission wants it after the goal, ``-1`` per collision, ``-5`` on a
    crash, ``-0.01`` per step. Only agents live at the start of the step are rewarded.

    **Success** (terminates all): Find Target = target detected by someone and every drone
    landed within ``home_radius`` of its takeoff point; Explore = coverage of the free area
    >= ``coverage_goal`` and every drone landed. Only drones taken out by an injected fault
    (``faults``) are excused; a drone crashed by a collision fails the mission (the episode runs
    on to the step limit, without success). In 2D mode (no landing) "landed" reads "stopped":
    horizontal speed <= ``land_speed``.

    **Collisions** (``collision_mode``): ``"crash"`` (default) — any contact with an obstacle,
    a wall or another drone at overlapping altitude (|dz| < 0.4 m) crashes the drone(s);
    ``"penalty"`` — counted and penalised, the drone keeps flying.

    **Infos** per live agent: this step's events only, as ints (`swarmzoo.envs.events`):
    ``took_off``, ``landed``, ``collision`` (contacts), ``crashed``, ``failed`` (injected
    fault), ``target_detected`` (the first step this agent sees the target). The same keys
    every step. On the step the episode ends each info also holds ``episode_metrics``: the numeric
    team metrics of `episode_metrics` (``time_to_find_s`` absent if never found). After reset:
    ``env.brief`` (`MissionBrief`; no scenario id, target or seed) and ``env.obs_layout``;
    ``env.episode_metrics()`` (time_s, coverage, target_found, time_to_find_s, success,
    collisions, path_length_m, drones_lost, drones_crashed, drones_failed,
    path_length_per_agent); ``env.snapshot()`` (privileged state for metrics and rendering).

    **Seeding**: ``reset(seed=s)`` (``s`` an int >= 0, else ValueError) seeds the env's one
    ``np.random.Generator`` (obstacle layout unless the scenario fixes ``layout_seed``, random
    target and zone, fault times); ``reset()`` without a seed continues that generator (fresh OS
    entropy if never seeded), as in Gymnasium. No reset ``options`` are defined; any given are
    ignored. ``snapshot()``, ``episode_metrics()`` and ``render()`` before the first reset raise
    RuntimeError.

    **Copying**: before the first reset the env pickles and (deep-)copies as its config (a fresh
    env); after it, copying raises TypeError (pymunk's C objects): give workers a constructor
    (``functools.partial(uav_swarm_v1.parallel_env, scenario, **overrides)``).

    **Limits** (bad input is a ValueError naming the field, within a second): see the budgets in
    `swarmzoo.envs.config` (grid cells, lidar rays, obstacle packing, ``random`` ranges) and
    `swarmzoo.envs.scenario_registry` (YAML size, depth, no anchors or aliases).

    **Performance**: this env is the one-world view of the batched core
    (`swarmzoo.envs.swarm_core.SwarmCore`, pymunk physics with 4 substeps per step, every sensor
    batched over drones in numpy); ``uav_swarm_v1.vector_env(scenario, num_envs=B)`` steps ``B``
    worlds of the same core together, and its world ``b`` plays bit for bit the episode this env
    plays from the same seed. ``swarmzoo-bench [--vector]`` measures env- and agent-steps/s.

    **Example** (checked by the test suite as a doctest):

    >>> import numpy as np
    >>> from swarmzoo.envs import FLIGHT_STATES, uav_swarm_v1
    >>> env = uav_swarm_v1.parallel_env(scenario="find_target_9x10")
    >>> obs, infos = env.reset(seed=0)
    >>> env.agents, env.observation_space("uav_0").shape, env.action_space("uav_0").shape
    (['uav_0', 'uav_1'], (45,), (4,))
    >>> rng = np.random.default_rng(0)
    >>> for _ in range(5):  # 0.5 s of random commands
    ...     actions = {a: rng.uniform(-1.0, 1.0, 4).astype(np.float32) for a in env.agents}
    ...     obs, rewards, terminations, truncations, infos = env.step(actions)
    >>> all(env.observation_space(a).contains(o) for a, o in obs.items())
    True
    >>> env.obs_layout.get(obs["uav_0"], "elapsed")
    array([0.5], dtype=float32)
    >>> FLIGHT_STATES[int(env.obs_layout.get(obs["uav_0"], "flight_state").argmax())]
    'flying'
    >>> sorted(infos["uav_0"])
    ['collision', 'crashed', 'failed', 'landed', 'target_detected', 'took_off']
    >>> env.close()

    **Version history**:

    * v1 — benchmark integrity. Success needs every drone not failed by an injected fault
      landed (at home for Find Target): a crashed drone fails the mission. Observations hold
      onboard quantities only: the ``progress`` field (ground-truth team coverage and "target
      found by anyone") became ``elapsed`` (s). Infos hold numeric per-step events only (no
      ``metrics``, no strings, no NaN); episode metrics add ``drones_lost`` /
      ``drones_crashed`` / ``drones_failed``. The brief lost ``scenario_id``. ``state()`` /
      ``state_space`` added for centralised training. Teammates are reported only within the
      proximity sensor's range (``lidar_range``; v0 had no limit, so a drone knew where every
      teammate was). ``n_mission_points`` defaults to a rule
      from the free area and the camera range instead of 8.
    * v0 — first release.
    """

    metadata: ClassVar[dict[str, Any]] = {
        "name": "uav_swarm_v1",
        "render_modes": ["human", "rgb_array"],
        "render_fps": 10,
        "is_parallelizable": True,
    }

    def __init__(
        self,
        scenario: str | ScenarioConfig = "explore_20x30",
        render_mode: str | None = None,
        **overrides: Any,
    ) -> None:
        if render_mode not in (None, "human", "rgb_array"):
            raise ValueError(
                f"render_mode: {render_mode!r} is not one of [None, 'human', 'rgb_array']"
            )
        self.render_mode = render_mode
        self.config = cfg = load_scenario(scenario, **overrides)
        ph = cfg.physics
        self.metadata = dict(self.metadata, render_fps=round(1.0 / ph.dt))
        self.n = n = cfg.n_agents
        self.possible_agents = [f"uav_{i}" for i in range(n)]
        self._index = {a: i for i, a in enumerate(self.possible_agents)}
        self.agents: list[str] = []
        self.obs_layout = ObsLayout(ph.lidar_rays, ph.n_teammates)
        self._act_dim = 3 if ph.mode == "2d" else 4
        self._obs_space, self._low, self._high = self._make_obs_space()
        # The marker's facing is a property of the (hidden) target, not of the camera: the brief's
        # camera model leaves it out; the env's own sensors keep it.
        self._brief_camera = dataclasses.replace(ph.camera, marker_facing_deg=None)
        self.state_layout = state_layout(n)
        self.state_space = self._make_state_space()
        self._act_space = spaces.Box(-1.0, 1.0, (self._act_dim,), dtype=np.float32)
        self._core: SwarmCore | None = None
        self.brief: MissionBrief | None = None

    # ---- spaces -----------------------------------------------------------------------------

    def _make_obs_space(self) -> tuple[spaces.Box, np.ndarray, np.ndarray]:
        cfg, ph, L = self.config, self.config.physics, self.obs_layout
        W, H = cfg.zone
        if cfg.random is not None:
            W = H = max(W, H, cfg.random.zone_m[1])
        zmax = ph.max_altitude
        vmax = 2.0 * ph.max_speed
        lo = np.zeros(L.size, dtype=np.float32)
        hi = np.zeros(L.size, dtype=np.float32)

        def put(name: str, low: list[float], high: list[float]) -> None:
            s = L.slices[name]
            k = s.stop - s.start
            lo[s] = np.resize(np.asarray(low, dtype=np.float32), k)
            hi[s] = np.resize(np.asarray(high, dtype=np.float32), k)

        put("pos", [0, 0, 0], [W, H, zmax])
        put("yaw", [-math.pi], [math.pi])
        put("vel", [-vmax, -vmax, -2 * ph.max_vz], [vmax, vmax, 2 * ph.max_vz])
        put("yaw_rate", [-ph.max_yaw_rate], [ph.max_yaw_rate])
        put("flight_state", [0], [1])
        put("lidar", [0], [ph.lidar_range])
        put("teammates", [-W, -H, -zmax, 0], [W, H, zmax, 1])
        put("target", [0, -W, -H, -zmax], [1, W, H, zmax])
        put("elapsed", [0], [cfg.max_steps * ph.dt])
        return spaces.Box(lo, hi, dtype=np.float32), lo, hi

    def _make_state_space(self) -> spaces.Box:
        lo_o, hi_o = self._low, self._high
        L, S = self.obs_layout, self.state_layout
        lo = np.zeros(S.size, dtype=np.float32)
        hi = np.ones(S.size, dtype=np.float32)
        per = [(name, L.slices[name]) for name in ("pos", "yaw", "vel", "flight_state")]
        for i in range(self.n):
            j = i * _STATE_PER_DRONE
            for _, sl in per:
                k = sl.stop - sl.start
                lo[j : j + k], hi[j : j + k] = lo_o[sl], hi_o[sl]
                j += k
        t = S["target_xyz"]
        lo[t], hi[t] = lo_o[L.slices["pos"]], hi_o[L.slices["pos"]]
        return spaces.Box(lo, hi, dtype=np.float32)

    def observation_space(self, agent: str) -> spaces.Box:
        return self._obs_space

    def action_space(self, agent: str) -> spaces.Box:
        return self._act_space

    # ---- reset ------------------------------------------------------------------------------

    def reset(
        self, seed: int | None = None, options: dict | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, dict]]:
        # ``options``: none are defined; accepted and ignored as PettingZoo's API test expects.
        if seed is not None and (
            isinstance(seed, (bool, np.bool_))
            or not isinstance(seed, (int, np.integer))
            or seed < 0
        ):
            raise ValueError(f"reset: seed must be an int >= 0 or None, got {seed!r}")
        core = self._core
        if core is None:
            core = self._core = SwarmCore(
                self.config, 1, self._low, self._high, self._brief_camera, self.obs_layout
            )
        core.reset_world(0, None if seed is None else int(seed))
        self.brief = core.brief(0, tuple(self.possible_agents))
        self.agents = list(self.possible_agents)
        self._cmd = np.zeros((1, self.n, 4))
        obs = core.observe()[0]
        infos = self._infos(None, self.agents, None)
        if self.render_mode == "human":
            self.render()
        return {a: obs[i] for i, a in enumerate(self.agents)}, infos

    @property
    def world(self) -> WorldView:
        """The physical world of the current episode (read-only view; privileged)."""
        self._need_reset("world")
        return WorldView(self._core.world, 0)

    @property
    def _layout(self):
        return self._core.layouts[0]

    # ---- step -------------------------------------------------------------------------------

    def _parse_actions(self, actions: dict[str, Any]) -> np.ndarray:
        """The ``(1, N, 4)`` command array of ``actions``, or a ValueError naming the agent.

        Accepted per live agent (`swarmzoo.envs.validation.action_vector`): a numpy array of
        integer or float dtype (or an object with ``__array__`` that converts to one, e.g. a CPU
        tensor), or a list/tuple of Python or numpy ints/floats, of shape ``(act_dim,)``.
        Refused with ValueError: strings (numeric ones too), bools and bool arrays, complex
        numbers, None and other objects, ints too large for a float (``10**400``), NaN/inf, a
        wrong shape, a missing live agent, an unknown agent name. ``actions`` not a dict:
        TypeError. Finite values outside [-1, 1] are clipped.
        """
        live = self.agents
        if not isinstance(actions, dict):
            raise TypeError(
                f"actions: must be a dict {{agent: action}}, got {type(actions).__name__}"
            )
        try:
            vals = [actions[a] for a in live]
        except KeyError:
            vals = None
        arr = None
        if vals is not None and all(type(v) is np.ndarray and v.dtype.kind in "iuf" for v in vals):
            try:
                arr = np.array(vals, dtype=np.float64)
            except ValueError:  # ragged shapes
                arr = None
        if arr is None or arr.shape != (len(live), self._act_dim):
            arr = self._explain_bad_actions(actions)
        if len(actions) != len(live):
            for a in actions:
                if a not in self._index:
                    from swarmzoo.envs.validation import short

                    raise ValueError(
                        f"actions: unknown agent {short(a, 60)}; agents are "
                        f"{self.possible_agents[:16]}"
                    )
        if np.count_nonzero(np.isfinite(arr)) != arr.size:
            from swarmzoo.envs.validation import short

            bad = live[int(np.flatnonzero(~np.isfinite(arr).all(axis=1))[0])]
            raise ValueError(
                f"actions[{bad!r}]: NaN or inf in {short(actions[bad])}; actions "
                f"must be finite (values outside [-1, 1] are clipped)"
            )
        np.minimum(arr, 1.0, out=arr)
        np.maximum(arr, -1.0, out=arr)
        if len(live) == self.n and self._act_dim == 4:
            return arr[None]
        cmd = self._cmd
        cmd.fill(0.0)
        lv = self._core.live[0]
        if self._act_dim == 4:
            cmd[0, lv] = arr
        else:
            cmd[0, lv, 0:2] = arr[:, 0:2]
            cmd[0, lv, 3] = arr[:, 2]
        return cmd

    def _explain_bad_actions(self, actions: dict[str, Any]) -> np.ndarray:
        """The slow path of `_parse_actions`: check each live agent's action in turn and return
        the stacked float64 array, or raise a ValueError naming the first bad agent."""
        from swarmzoo.envs.validation import action_vector

        rows = []
        for a in self.agents:
            if a not in actions:
                raise ValueError(
                    f"actions: missing action for live agent {a!r}; every agent in "
                    f"env.agents needs one"
                )
            rows.append(action_vector(actions[a], a, self._act_dim))
        return np.stack(rows) if rows else np.zeros((0, self._act_dim))

    # ---- copying --------------------------------------------------------------------------

    def __reduce__(self) -> tuple:
        """Pickle / ``copy.copy`` / ``copy.deepcopy`` support, before the first reset only.

        Before `reset` the env is its config: a copy is a fresh env built from the same
        `ScenarioConfig` and ``render_mode``. After `reset` it holds a pymunk space (C objects
        that cannot be copied or pickled faithfully), so copying raises TypeError: give worker
        processes a constructor instead (``functools.partial(uav_swarm_v1.parallel_env,
        scenario, **overrides)``) and reset each copy with its own seed; the same seed gives the
        same episode bit for bit.
        """
        if getattr(self, "brief", None) is not None or getattr(self, "_core", None) is not None:
            raise TypeError(
                f"{type(self).__name__} cannot be pickled or copied after reset(): it holds a "
                "pymunk space (C objects). Copy or pickle it before the first reset, or pass a "
                "constructor to workers instead, e.g. functools.partial(uav_swarm_v1."
                "parallel_env, scenario, **overrides), and reset each env with its own seed"
            )
        return (type(self), (self.config, self.render_mode))

    def __deepcopy__(self, memo: dict) -> UavSwarmEnv:
        cls, args = self.__reduce__()
        return cls(*args)

    def step(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        if not self.agents:
            raise RuntimeError(
                "step() called with no live agents (before reset() or after the "
                "episode ended); call reset()"
            )
        cmd = self._parse_actions(actions)
        r = self._core.step(cmd)
        live_names = self.agents
        index = self._index
        obs, rl = r.obs[0], r.rewards[0].tolist()
        success, truncate = bool(r.success[0]), bool(r.truncated[0])
        out = r.out[0]
        if len(live_names) == self.n and not np.count_nonzero(out):
            terminations = dict.fromkeys(live_names, success)
            truncations = dict.fromkeys(live_names, truncate and not success)
            rewards = dict(zip(live_names, rl))
            observations = dict(zip(live_names, obs))
        else:
            idx = [index[a] for a in live_names]
            out_list = out.tolist()
            terminations = {a: success or out_list[i] for a, i in zip(live_names, idx)}
            truncations = {a: truncate and not terminations[a] for a in live_names}
            rewards = {a: rl[i] for a, i in zip(live_names, idx)}
            observations = {a: obs[i] for a, i in zip(live_names, idx)}
        ended = bool(r.ended[0])
        events = None if r.events is None else r.events[0]
        infos = self._infos(events, live_names, ended)
        if ended:
            self.agents = []
        elif np.count_nonzero(out):
            self.agents = [a for a in live_names if not out[index[a]]]
        if self.render_mode == "human":
            self.render()
        return observations, rewards, terminations, truncations, infos

    # ---- helpers ----------------------------------------------------------------------------

    def _metrics(self) -> dict[str, Any]:
        return self._core.metrics(0)

    def _infos(
        self, events: np.ndarray | None, names: list[str], final: bool | None
    ) -> dict[str, dict]:
        index = self._index
        if events is None:
            out = {a: dict(_NO_EVENTS) for a in names}
        else:
            rows = events.tolist()
            out = {a: dict(zip(EVENT_NAMES, rows[index[a]])) for a in names}
        if final:
            m = self._metrics()
            ep = {
                k: (float(v) if isinstance(v, float) else int(v))
                for k, v in m.items()
                if not (isinstance(v, float) and math.isnan(v))
            }
            for a in names:
                out[a]["episode_metrics"] = dict(ep)
        return out

    # ---- public extras ----------------------------------------------------------------------

    def _need_reset(self, what: str) -> None:
        if self.brief is None:
            raise RuntimeError(f"{what}() called before reset(); call reset() first")

    def episode_metrics(self) -> dict[str, Any]:
        """Team metrics so far plus ``path_length_per_agent`` (dict agent -> m)."""
        self._need_reset("episode_metrics")
        m = self._metrics()
        m["path_length_per_agent"] = dict(
            zip(self.possible_agents, self._core.world.path_length[0].tolist())
        )
        return m

    def state(self) -> np.ndarray:
        """The global state (training-time only: a centralised critic's input; see the class
        docstring and `state_layout`). Never for a policy acting in evaluation."""
        self._need_reset("state")
        S, sp = self.state_layout, self.state_space
        return self._core.state(S, S.size, sp.low, sp.high)[0]

    def snapshot(self) -> dict[str, Any]:
        """Privileged world state (metrics and rendering only, never for policies)."""
        self._need_reset("snapshot")
        return self._core.snapshot(0, self.possible_agents)

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            return None
        self._need_reset("render")
        from swarmzoo.envs.render import render_frame

        frame = render_frame(self.snapshot())
        if self.render_mode != "human":
            return frame
        # "human": draw into a pygame window (swarmzoo.envs.render_window), return None.
        if getattr(self, "_window", None) is None:
            from swarmzoo.envs.render_window import RenderWindow

            self._window = RenderWindow(fps=self.metadata.get("render_fps", 10))
        self._window.show(frame)
        return None

    def close(self) -> None:
        window = getattr(self, "_window", None)
        if window is not None:
            window.close()
            self._window = None
