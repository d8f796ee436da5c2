"""The PettingZoo parallel env of swarmzoo (`swarmzoo.envs.uav_swarm_v1`)."""

from __future__ import annotations

import dataclasses
import math
from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv
from swarmzoo.envs import layout as layout_mod
from swarmzoo.envs import rewards as mission
from swarmzoo.envs.brief import CommsConfig, MissionBrief, default_mission_points
from swarmzoo.envs.config import ScenarioConfig
from swarmzoo.envs.events import EVENT_NAMES
from swarmzoo.envs.observation_layout import FLIGHT_STATES, ObsLayout
from swarmzoo.envs.rewards import step_rewards
from swarmzoo.envs.scenario_registry import load_scenario
from swarmzoo.envs.sensors import SensorSuite
from swarmzoo.envs.world import CRASHED, FAILED, FLYING, STATE_NAMES, World

_ONE_HOT = np.eye(len(FLIGHT_STATES))
_NO_EVENTS = dict.fromkeys(EVENT_NAMES, 0)
#: Global-state entries per drone: pos(3), yaw(1), vel(3), flight_state one-hot(4).
_STATE_PER_DRONE = 11


def state_layout(n_agents: int) -> dict[str, slice]:
    """Named slices of the global state vector of an ``n_agents`` swarm (`UavSwarmEnv.state`).

    ``drones`` is ``n_agents`` rows of pos(3), yaw(1), vel(3), flight_state(4), flattened.
    """
    d = n_agents * _STATE_PER_DRONE
    out = {"drones": slice(0, d), "elapsed_frac": slice(d, d + 1), "coverage": slice(d + 1, d + 2),
           "target_found": slice(d + 2, d + 3), "target_present": slice(d + 3, d + 4),
           "target_xyz": slice(d + 4, d + 7)}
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
    keys and impossible values raise ValueError. ``render_mode``: None or ``"rgb_array"``.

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

    **Global state** (``state()``, ``state_space``; for centralised training only, e.g. a MAPPO
    critic, never for a policy acting in evaluation): per drone (all ``possible_agents``, in
    order) pos(3), yaw(1), vel(3), flight_state one-hot(4); then elapsed fraction
    ``t / (max_steps dt)``, team coverage fraction, target found (0/1), target present (0/1),
    target x, y, z (zeros without a target). Layout: `state_layout`. Drones start landed on their takeoff
    points facing +y (yaw pi/2); in 2D mode flying at ``cruise_altitude``.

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

    **Performance**: one pymunk world (4 substeps per step), every sensor batched over drones
    in numpy; ``python -m swarmzoo.eval.bench_env`` measures env- and agent-steps/s.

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

    metadata: ClassVar[dict[str, Any]] = {"name": "uav_swarm_v1", "render_modes": ["rgb_array"],
                                          "render_fps": 10, "is_parallelizable": True}

    def __init__(self, scenario: str | ScenarioConfig = "explore_20x30",
                 render_mode: str | None = None, **overrides: Any) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode: {render_mode!r} is not one of [None, 'rgb_array']")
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
        self._rng: np.random.Generator | None = None
        self._sensor_key: tuple | None = None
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
                lo[j:j + k], hi[j:j + k] = lo_o[sl], hi_o[sl]
                j += k
        t = S["target_xyz"]
        lo[t], hi[t] = lo_o[L.slices["pos"]], hi_o[L.slices["pos"]]
        return spaces.Box(lo, hi, dtype=np.float32)

    def observation_space(self, agent: str) -> spaces.Box:
        return self._obs_space

    def action_space(self, agent: str) -> spaces.Box:
        return self._act_space

    # ---- reset ------------------------------------------------------------------------------

    def reset(self, seed: int | None = None,
              options: dict | None = None) -> tuple[dict[str, np.ndarray], dict[str, dict]]:
        # ``options``: none are defined; accepted and ignored as PettingZoo's API test expects.
        if seed is not None:
            if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)) \
                    or seed < 0:
                raise ValueError(f"reset: seed must be an int >= 0 or None, got {seed!r}")
            self._rng = np.random.default_rng(seed)
        elif self._rng is None:
            self._rng = np.random.default_rng()
        rng = self._rng
        cfg, ph = self.config, self.config.physics
        lay_rng = rng if cfg.layout_seed is None else np.random.default_rng(cfg.layout_seed)
        lay = layout_mod.generate(cfg, lay_rng)
        self._layout = lay
        self.world = World(lay.zone, lay.obstacles, lay.takeoff, ph, cfg.cruise_altitude)
        key = (lay.zone, lay.obstacles.tobytes())
        if key != self._sensor_key:
            self.sensors = SensorSuite(lay.zone, lay.obstacles, ph.camera, ph.lidar_rays,
                                       ph.lidar_range, ph.drone_radius, ph.coverage_cell,
                                       ph.n_teammates)
            self._sensor_key = key
        self.sensors.reset()
        self._target = lay.target
        self._faults = self._draw_faults(rng)
        # A camera with a detection ramp or position noise draws from its own stream, spawned
        # here (after everything else, so the default, exact camera leaves the stream as it was).
        self._sensor_rng = (None if self.sensors.camera_is_deterministic
                            else np.random.default_rng(int(rng.integers(2**63))))
        k = cfg.n_mission_points
        if k is None or cfg.random is not None:  # the rule, on the drawn zone for ``random``
            k = default_mission_points(lay.zone, lay.obstacles, ph.camera.detection_range_m)
        self.brief = MissionBrief(
            mission=cfg.mission, zone_size=lay.zone, agents=tuple(self.possible_agents),
            takeoff_points=lay.takeoff, obstacles=lay.obstacles,
            cruise_altitude_m=cfg.cruise_altitude, camera=self._brief_camera, dt=ph.dt,
            max_steps=cfg.max_steps, drone_radius_m=ph.drone_radius, max_speed_mps=ph.max_speed,
            max_vz_mps=ph.max_vz, max_yaw_rate_rps=ph.max_yaw_rate, max_accel_mps2=ph.max_accel,
            home_radius_m=cfg.home_radius, coverage_goal=cfg.coverage_goal, n_mission_points=k,
            obs_layout=self.obs_layout, mode=ph.mode,
            comms=CommsConfig(cfg.comms_latency_s, cfg.comms_loss_prob),
            lidar_range_m=ph.lidar_range)
        self.agents = list(self.possible_agents)
        self._live = np.ones(self.n, dtype=bool)
        self._steps = 0
        self._target_found = False
        self._time_to_find = math.nan
        self._success = False
        self._seen_target = np.zeros(self.n, dtype=bool)
        self._goal_landed = np.zeros(self.n, dtype=bool)
        self._end_step = np.full(self.n, -1)
        self._traj = np.empty((256, self.n, 2), dtype=np.float32)
        self._traj[0] = self.world.pos
        self._traj_len = 1
        self._cmd = np.zeros((self.n, 4))
        self._dt = ph.dt
        self._max_steps = cfg.max_steps
        self._weights = ph.rewards
        self._no_target = np.zeros((self.n, 4))
        self._elapsed = np.zeros((self.n, 1))
        self._mate_range2 = float(ph.lidar_range) ** 2
        obs = self._observe()
        infos = self._infos(None, self.agents, None)
        return {a: obs[i] for i, a in enumerate(self.agents)}, infos

    def _draw_faults(self, rng: np.random.Generator) -> list[tuple[float, int]]:
        out = []
        for f in self.config.faults:
            t = f.time_s if f.time_s is not None else float(rng.uniform(*f.window_s))
            i = f.agent if f.agent is not None else int(rng.integers(self.n))
            out.append((t, i))
        return sorted(out)

    # ---- step -------------------------------------------------------------------------------

    def _parse_actions(self, actions: dict[str, Any]) -> np.ndarray:
        """The ``(N, 4)`` command array of ``actions``, or a ValueError naming the agent.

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
            raise TypeError(f"actions: must be a dict {{agent: action}}, got "
                            f"{type(actions).__name__}")
        try:
            vals = [actions[a] for a in live]
        except KeyError:
            vals = None
        arr = None
        if vals is not None and all(type(v) is np.ndarray and v.dtype.kind in "iuf"
                                    for v in vals):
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

                    raise ValueError(f"actions: unknown agent {short(a, 60)}; agents are "
                                     f"{self.possible_agents[:16]}")
        if np.count_nonzero(np.isfinite(arr)) != arr.size:
            from swarmzoo.envs.validation import short

            bad = live[int(np.flatnonzero(~np.isfinite(arr).all(axis=1))[0])]
            raise ValueError(f"actions[{bad!r}]: NaN or inf in {short(actions[bad])}; actions "
                             f"must be finite (values outside [-1, 1] are clipped)")
        np.minimum(arr, 1.0, out=arr)
        np.maximum(arr, -1.0, out=arr)
        if len(live) == self.n and self._act_dim == 4:
            return arr
        cmd = self._cmd
        cmd.fill(0.0)
        if self._act_dim == 4:
            cmd[self._live] = arr
        else:
            cmd[self._live, 0:2] = arr[:, 0:2]
            cmd[self._live, 3] = arr[:, 2]
        return cmd

    def _explain_bad_actions(self, actions: dict[str, Any]) -> np.ndarray:
        """The slow path of `_parse_actions`: check each live agent's action in turn and return
        the stacked float64 array, or raise a ValueError naming the first bad agent."""
        from swarmzoo.envs.validation import action_vector

        rows = []
        for a in self.agents:
            if a not in actions:
                raise ValueError(f"actions: missing action for live agent {a!r}; every agent in "
                                 f"env.agents needs one")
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
        if getattr(self, "brief", None) is not None or hasattr(self, "world"):
            raise TypeError(
                f"{type(self).__name__} cannot be pickled or copied after reset(): it holds a "
                "pymunk space (C objects). Copy or pickle it before the first reset, or pass a "
                "constructor to workers instead, e.g. functools.partial(uav_swarm_v1."
                "parallel_env, scenario, **overrides), and reset each env with its own seed")
        return (type(self), (self.config, self.render_mode))

    def __deepcopy__(self, memo: dict) -> UavSwarmEnv:
        cls, args = self.__reduce__()
        return cls(*args)

    def step(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        if not self.agents:
            raise RuntimeError("step() called with no live agents (before reset() or after the "
                               "episode ended); call reset()")
        cmd = self._parse_actions(actions)
        w = self.world
        took_off, landed, coll, crashed = w.step(cmd)
        self._steps += 1
        t = self._steps * self._dt
        failed = None
        while self._faults and self._faults[0][0] <= t + 1e-9:
            _, i = self._faults.pop(0)
            if w.fail(i):
                failed = np.zeros(self.n, dtype=bool) if failed is None else failed
                failed[i] = True
        cov_before = self.sensors.coverage_fraction
        obs = self._observe()
        new_cov = self.sensors.coverage_fraction - cov_before
        first_det = False
        vis = self._vis
        newly_seen = None
        if vis is not None and np.count_nonzero(vis):
            if not self._target_found:
                self._target_found, first_det, self._time_to_find = True, True, t
            newly_seen = vis & ~self._seen_target
            self._seen_target |= vis
        no = w.no_events
        goal_landed, success = no, False
        if self._goal_met():
            goal_landed = self._landed_goal(landed)
            success = self._check_success()
        self._success = success
        rew = step_rewards(self._weights, new_cov, first_det, success, coll, crashed,
                           goal_landed)
        self._record_traj()
        # Events: an (N, len(EVENT_NAMES)) int table, built only on steps that have some.
        events = None
        if (took_off is not no or landed is not no or coll is not w.no_collisions
                or failed is not None or newly_seen is not None):
            events = np.zeros((self.n, len(EVENT_NAMES)), dtype=np.int64)
            for k, arr in enumerate((took_off, landed, coll, crashed, failed, newly_seen)):
                if arr is not None and arr is not no and arr is not w.no_collisions:
                    events[:, k] = arr
        live_names = self.agents
        truncate = self._steps >= self._max_steps
        out_now = None
        if crashed is not no or failed is not None:
            out_now = (w.state >= CRASHED) & self._live
        rl = rew.tolist()
        if out_now is None and len(live_names) == self.n:
            terminations = dict.fromkeys(live_names, success)
            truncations = dict.fromkeys(live_names, truncate and not success)
            rewards = dict(zip(live_names, rl))
            observations = dict(zip(live_names, obs))
        else:
            idx = [self._index[a] for a in live_names]
            out_list = out_now.tolist() if out_now is not None else [False] * self.n
            terminations = {a: success or out_list[i] for a, i in zip(live_names, idx)}
            truncations = {a: truncate and not terminations[a] for a in live_names}
            rewards = {a: rl[i] for a, i in zip(live_names, idx)}
            observations = {a: obs[i] for a, i in zip(live_names, idx)}
        ended = success or truncate or (out_now is not None
                                        and not np.count_nonzero(self._live & ~out_now))
        infos = self._infos(events, live_names, ended)
        if success or truncate:
            self._end_step[self._live] = self._traj_len
            self._live[:] = False
            self.agents = []
        elif out_now is not None and out_now.any():
            self._end_step[out_now] = self._traj_len
            self._live &= ~out_now
            self.agents = [a for a in live_names if not out_list[self._index[a]]]
        return observations, rewards, terminations, truncations, infos

    # ---- helpers ----------------------------------------------------------------------------

    def _observe(self) -> np.ndarray:
        w, s = self.world, self.sensors
        active = w.flying
        pos3 = np.concatenate((w.pos, w.z[:, None]), axis=1)
        lidar = s.lidar(w.pos, w.yaw, active)
        vis = rel = None
        if self._target is not None:
            if self._sensor_rng is None:  # the default camera: exact, no draw
                vis = s.target_visible(pos3, w.yaw, self._target, active)
            else:
                vis, rel = s.target_observation(pos3, w.yaw, self._target, active,
                                                rng=self._sensor_rng)
        self._vis = vis
        if w.n_landed < self.n:
            s.update_coverage(w.pos, w.yaw, active)
        mates = s.nearest_teammates(pos3, w.state <= FLYING)
        # A proximity sensor: teammates beyond its range (the lidar's) are not reported.
        d2 = np.einsum("nmk,nmk->nm", mates[..., :3], mates[..., :3])
        far = d2 > self._mate_range2
        if np.count_nonzero(far):
            mates[far] = 0.0
        seen = vis is not None and np.count_nonzero(vis) > 0
        if seen:
            tgt = np.zeros((self.n, 4))
            tgt[:, 0] = vis
            if rel is None:
                rel = self._target[None, :] - pos3
                rel[~vis] = 0.0
            tgt[:, 1:] = rel
        else:
            tgt = self._no_target
        el = self._elapsed
        el.fill(self._steps * self._dt)
        o = np.concatenate((pos3, w.yaw[:, None], w.vel, w.vz[:, None], w.yaw_rate[:, None],
                            _ONE_HOT[w.state], lidar, mates.reshape(self.n, -1), tgt, el),
                           axis=1, dtype=np.float32)
        np.minimum(o, self._high, out=o)
        np.maximum(o, self._low, out=o)
        return o

    def _goal_met(self) -> bool:
        return mission.goal_met(self.config.mission, self._target_found,
                                self.sensors.coverage_fraction, self.config.coverage_goal)

    def _landed_goal(self, landed: np.ndarray) -> np.ndarray:
        """Agents parked where the mission wants them for the first time (goal already met)."""
        w, cfg = self.world, self.config
        if cfg.physics.mode == "2d":
            landed = mission.parked(w, True)
        if cfg.mission == "find_target":
            landed = landed & mission.at_home(w.pos, self._layout.takeoff, cfg.home_radius)
        new = landed & ~self._goal_landed & self._live
        self._goal_landed |= new
        return new

    def _check_success(self) -> bool:
        cfg = self.config
        return mission.success(self.world, cfg.mission, cfg.physics.mode == "2d",
                               self._layout.takeoff, cfg.home_radius)

    def _record_traj(self) -> None:
        if self._traj_len == len(self._traj):
            self._traj = np.concatenate([self._traj, np.empty_like(self._traj)])
        self._traj[self._traj_len] = self.world.pos
        self._traj_len += 1

    def _metrics(self) -> dict[str, Any]:
        w = self.world
        crashed = int(np.count_nonzero(w.state == CRASHED))
        failed = int(np.count_nonzero(w.state == FAILED))
        return {"time_s": self._steps * self._dt,
                "coverage": self.sensors.coverage_fraction,
                "target_found": self._target_found, "time_to_find_s": self._time_to_find,
                "success": self._success, "collisions": w.total_collisions,
                "path_length_m": float(w.path_length.sum()),
                "drones_lost": crashed + failed, "drones_crashed": crashed,
                "drones_failed": failed}

    def _infos(self, events: np.ndarray | None, names: list[str],
               final: bool | None) -> dict[str, dict]:
        index = self._index
        if events is None:
            out = {a: dict(_NO_EVENTS) for a in names}
        else:
            rows = events.tolist()
            out = {a: dict(zip(EVENT_NAMES, rows[index[a]])) for a in names}
        if final:
            m = self._metrics()
            ep = {k: (float(v) if isinstance(v, float) else int(v)) for k, v in m.items()
                  if not (isinstance(v, float) and math.isnan(v))}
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
        m["path_length_per_agent"] = dict(zip(self.possible_agents,
                                              self.world.path_length.tolist()))
        return m

    def state(self) -> np.ndarray:
        """The global state (training-time only: a centralised critic's input; see the class
        docstring and `state_layout`). Never for a policy acting in evaluation."""
        self._need_reset("state")
        w, S = self.world, self.state_layout
        per = np.concatenate((w.pos, w.z[:, None], w.yaw[:, None], w.vel, w.vz[:, None],
                              _ONE_HOT[w.state]), axis=1)
        out = np.zeros(S.size, dtype=np.float64)
        out[:self.n * _STATE_PER_DRONE] = per.ravel()
        out[S["elapsed_frac"]] = self._steps / self._max_steps
        out[S["coverage"]] = self.sensors.coverage_fraction
        out[S["target_found"]] = 1.0 if self._target_found else 0.0
        if self._target is not None:
            out[S["target_present"]] = 1.0
            out[S["target_xyz"]] = self._target
        lo, hi = self.state_space.low, self.state_space.high
        return np.clip(out, lo, hi).astype(np.float32)

    def snapshot(self) -> dict[str, Any]:
        """Privileged world state (metrics and rendering only, never for policies)."""
        self._need_reset("snapshot")
        w, s = self.world, self.sensors
        end = np.where(self._end_step < 0, self._traj_len, self._end_step)
        return {
            "zone_size": self._layout.zone, "obstacles": self._layout.obstacles.copy(),
            "positions": np.column_stack((w.pos, w.z)), "yaws": w.yaw.copy(),
            "flight_states": [STATE_NAMES[k] for k in w.state.tolist()],
            "trajectories": [self._traj[:end[i], i].astype(np.float64) for i in range(self.n)],
            "coverage": s.coverage.copy(), "free_mask": s.free_mask.copy(),
            "cell_size": s.cell_size,
            "target": None if self._target is None else self._target.copy(),
            "target_found": self._target_found, "takeoff_points": self._layout.takeoff.copy(),
            "camera_hfov": self.config.physics.camera.hfov_rad,
            "camera_range": float(s.detection_range),
            "drone_radius": self.config.physics.drone_radius,
            "time_s": self._steps * self.config.physics.dt, "agents": list(self.possible_agents),
        }

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            return None
        self._need_reset("render")
        from swarmzoo.envs.render import render_frame

        return render_frame(self.snapshot())

    def close(self) -> None:
        pass

