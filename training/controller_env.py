"""Goal-conditioned low-level controller task on the real env (``swarmzoo-train controller``).

`ControllerEnv` is a PettingZoo ``ParallelEnv`` over ``uav_swarm_v2``: a swarm takes off
(scripted, to the cruise altitude, as the AMP's Takeoff task does), then each drone is given a
goal and the path planner's waypoints to it (`swarmzoo.planners.paths.PathPlanner`, the AMP's own
trajectory planner with the same clearance), and must fly them; on arrival it gets a new goal
(or, with ``hold_prob``, first holds its spot for 2-6 s as the AMP's scan does).
Goals are drawn from the reset seed: its own takeoff point (the AMP's ReturnHome), a point a few
metres away (consecutive mission points), a point beyond a teammate (crossing traffic) or
anywhere free in the zone; a goal within ``min_goal_dist_m`` of the drone is re-drawn, so the
arrival bonus is never paid twice without a move. Obstacle layouts are drawn from the reset seed
too (the scenarios' ``layout_seed`` is unset), so the controller is trained on many layouts and
evaluated on unseen ones.

**Swarm size and take-off layout** are drawn per episode from the reset seed too: ``n_agents``
is one size or a range ``[lo, hi]``, ``takeoff_layouts`` a list of the env's layouts (``edge``:
a row along the bottom side, 1.25 m apart with 16 drones in 20 m as in ``explore_swarm_64``;
``clustered``: a 1.2 m grid in a corner). Sizes a scenario cannot hold are left out of its draw
(``n_agents_range`` says what remains; the ``random`` scenario's smallest zone side grows until
the drones fit). ``possible_agents`` are those of the largest size, so in a `ParallelVecEnv` an
episode with fewer drones leaves the rest of its copy's rows inactive (and out of `MaskedPPO`'s
loss).

* **Observation**: `swarmzoo.baselines.learned_features.controller_features` — the env's own
  observation fields a flight controller needs (velocity, altitude, yaw rate, flight state,
  lidar, nearest teammates) plus the relative waypoint features the AMP supplies (current and
  next waypoint, distance, is-goal flag, remaining path length), in the heading frame.
* **Action**: the env's velocity command ``[v_fwd, v_left, vz, yaw_rate]`` in the heading frame
  (`heading_to_world` turns it into the env's world-frame command).
* **Reward** (`ControllerRewards`): progress along the path (m gained), an arrival bonus when the
  drone stops on the goal as the AMP's MoveToPoint requires (within 0.2 m, slower than 0.3 m/s,
  altitude within 0.12 m), a time penalty, altitude-error and proximity penalties (lidar range
  under ``proximity_m`` to an obstacle, wall or drone), a cross-track penalty (distance to the
  current leg of the path: the planner's paths keep only a 0.2 m margin), a small reward for
  facing the waypoint
  (the camera looks ahead, as with the scripted controller), collision and crash penalties.
* **Collisions**: ``collision_mode`` is the env's (default ``"crash"``, as in evaluation).
  With ``end_on_crash`` a crash ends the episode for the whole copy (the crashed drone is
  terminated, the others truncated, so PPO bootstraps them), which keeps dead rows out of the
  vectorised batch. ``"penalty"`` mode is available (contacts penalised, no termination).
* **Episode**: ``episode_steps`` control steps after the take-off, then truncation.
* **No ground station, no messages**: the learner flies drones only, so the env is made with
  ``station="none"`` (its agents are the drones) and without ``comm_dim`` or ``packets``: the
  observation fields the controller reads are the same as in a mission with a station, where
  the drones' AMPs run it (`swarmzoo.baselines.learned.LearnedMoveController`).
"""

from __future__ import annotations

import functools
import math
from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv
from swarmzoo.baselines.learned_features import (
    WaypointTracker,
    controller_features,
    heading_to_world,
    n_features,
)
from swarmzoo.envs import uav_swarm_v2
from swarmzoo.envs.config_limits import TAKEOFF_LAYOUTS
from swarmzoo.envs.events import events_of
from swarmzoo.envs.seeding import draw_train_seed
from swarmzoo.planners.paths import PathPlanner
from swarmzoo.planners.sampling import project_to_free, sample_zone

# The imitation warm start (behaviour cloning, the trainer's `pretrain`) is in controller_bc;
# its names stay importable from here (runs.py and the tests use them).
from swarmzoo.training.controller_bc import (  # noqa: F401
    _near_mate_weights,
    collect_demonstrations,
    expert_action,
    pretrain,
)
from swarmzoo.training.controller_rewards import ControllerRewards, controller_reward


def _size_range(n_agents: Any) -> tuple[int, int]:
    """``n_agents`` as ``(lo, hi)``: an int is one size, a pair ``[lo, hi]`` a range."""
    if isinstance(n_agents, (list, tuple)):
        if len(n_agents) != 2:
            raise ValueError(f"ControllerEnv.n_agents: an int or [lo, hi], got {n_agents!r}")
        lo, hi = int(n_agents[0]), int(n_agents[1])
    else:
        lo = hi = int(n_agents)
    if not 1 <= lo <= hi:
        raise ValueError(f"ControllerEnv.n_agents: need 1 <= lo <= hi, got {n_agents!r}")
    return lo, hi


class ControllerEnv(ParallelEnv):
    """Waypoint flight on ``uav_swarm_v2`` for training the learned controller.

    Args:
        scenario: env scenario id (layouts are drawn from the reset seed).
        n_agents: drones per episode, or ``[lo, hi]`` to draw the size per episode.
        episode_steps: control steps per episode (after the scripted take-off).
        collision_mode: the env's ``"crash"`` or ``"penalty"``.
        end_on_crash: a crash ends the episode of every drone of this copy.
        random_obstacle_density: ``(lo, hi)`` obstacles per 100 m^2 for the ``random`` scenario.
        rewards: reward weights.
        home_goal_prob, near_goal_prob, mate_goal_prob: goal mix: own takeoff point, a point
            0.5-5 m away, a point ``mate_goal_m`` beyond another drone as seen from this one
            (its path runs past that drone: crossing traffic); ``lane_goal_prob``: a point 3-10 m
            straight ahead along y, toward the far side (with the ``edge`` take-off, neighbours
            fly parallel lanes 1.25 m apart whose paths merge around obstacles, as in
            ``explore_swarm_64``); the rest anywhere free.
        hold_prob: after an arrival, probability of holding position for 2-6 s (as the AMP's
            scan at a mission point does), so teammates meet hovering drones too.
        takeoff_layouts: take-off layouts drawn per episode (None: the scenario's own).
        min_goal_dist_m: a goal closer than this to the drone when drawn is re-drawn (above the
            AMP's 0.2 m arrival tolerance, so every arrival bonus needs a move).
        clearance_margin_m: path clearance beyond the drone radius (the GMP's default 0.2 m).
        advance_radius_m: intermediate waypoints count as passed within this distance.
        proximity_m: lidar range below which the proximity penalty ramps up (contact at the
            drone radius).
    """

    metadata: ClassVar[dict] = {"name": "swarmzoo_controller_v0", "render_modes": []}

    def __init__(
        self,
        scenario: str = "random",
        n_agents: int | tuple[int, int] | list[int] = 4,
        episode_steps: int = 500,
        collision_mode: str = "crash",
        end_on_crash: bool = True,
        random_obstacle_density: tuple[float, float] | None = None,
        rewards: ControllerRewards | dict | None = None,
        home_goal_prob: float = 0.25,
        near_goal_prob: float = 0.25,
        mate_goal_prob: float = 0.0,
        lane_goal_prob: float = 0.0,
        hold_prob: float = 0.0,
        clearance_margin_m: float = 0.2,
        advance_radius_m: float = 0.25,
        proximity_m: float = 0.55,
        takeoff_layouts: tuple[str, ...] | list[str] | None = None,
        min_goal_dist_m: float = 0.5,
        mate_goal_m: tuple[float, float] | list[float] = (1.0, 3.0),
        render_mode: str | None = None,
    ) -> None:
        if episode_steps < 1:
            raise ValueError(f"ControllerEnv.episode_steps: must be >= 1, got {episode_steps}")
        probs = (home_goal_prob, near_goal_prob, mate_goal_prob, lane_goal_prob)
        if min(probs) < 0 or sum(probs) > 1 or not 0 <= hold_prob <= 1:
            raise ValueError(
                "ControllerEnv: goal probabilities must be >= 0 with sum <= 1 and "
                "hold_prob in [0, 1]"
            )
        self.scenario = scenario
        lo, hi = _size_range(n_agents)
        layouts = tuple(takeoff_layouts) if takeoff_layouts else (None,)
        for lay in layouts:
            if lay is not None and lay not in TAKEOFF_LAYOUTS:
                raise ValueError(
                    f"ControllerEnv.takeoff_layouts: {lay!r} is not one of {list(TAKEOFF_LAYOUTS)}"
                )
        if min_goal_dist_m < 0:
            raise ValueError(f"ControllerEnv.min_goal_dist_m: must be >= 0, got {min_goal_dist_m}")
        if not 0 <= mate_goal_m[0] <= mate_goal_m[1]:
            raise ValueError(f"ControllerEnv.mate_goal_m: need 0 <= lo <= hi, got {mate_goal_m}")
        if random_obstacle_density is not None and scenario != "random":
            raise ValueError("ControllerEnv.random_obstacle_density: only for scenario 'random'")
        self._density = None if random_obstacle_density is None else list(random_obstacle_density)
        self._collision_mode = collision_mode
        self._envs: dict[tuple[int, str | None], Any] = {}
        # Every (swarm size, takeoff layout) this scenario can hold: sizes that do not fit its
        # zone (e.g. 30 drones in the edge rows of a 9 m side) are left out of the draw.
        self._options = [
            (n, lay)
            for n in range(lo, hi + 1)
            for lay in layouts
            if self._world(n, lay) is not None
        ]
        if not self._options:
            raise ValueError(
                f"ControllerEnv: no swarm size in [{lo}, {hi}] fits scenario {scenario!r}"
            )
        n_max = max(n for n, _ in self._options)
        self.n_agents_range = (min(n for n, _ in self._options), n_max)
        self.takeoff_layouts = layouts
        self.env = self._world(*next(o for o in self._options if o[0] == n_max))
        self.scenario = scenario
        self.render_mode = render_mode
        self.possible_agents = list(self.env.possible_agents)
        self.agents: list[str] = []
        self.layout = self.env.obs_layout
        self.episode_steps = int(episode_steps)
        self.end_on_crash = bool(end_on_crash)
        if isinstance(rewards, dict):
            rewards = ControllerRewards(**rewards)
        self.rewards = rewards or ControllerRewards()
        self.home_goal_prob, self.near_goal_prob = float(home_goal_prob), float(near_goal_prob)
        self.mate_goal_prob, self.hold_prob = float(mate_goal_prob), float(hold_prob)
        self.lane_goal_prob = float(lane_goal_prob)
        self.clearance_margin_m = float(clearance_margin_m)
        self.advance_radius_m = float(advance_radius_m)
        self.proximity_m = float(proximity_m)
        self.min_goal_dist_m = float(min_goal_dist_m)
        self.mate_goal_m = (float(mate_goal_m[0]), float(mate_goal_m[1]))
        self._obs_space = spaces.Box(-1.0, 1.0, (n_features(self.layout),), np.float32)
        self._act_space = spaces.Box(-1.0, 1.0, (4,), np.float32)
        self._rng: np.random.Generator | None = None

    def _world(self, n: int, layout: str | None):
        """The one-world env for ``n`` drones and ``layout`` (cached; None if it cannot hold
        them). For the ``random`` scenario the smallest zone side grows until ``n`` fit."""
        key = (n, layout)
        if key not in self._envs:
            self._envs[key] = None
            over: dict[str, Any] = {
                "n_agents": int(n),
                "collision_mode": self._collision_mode,
                "station": "none",  # the learner flies drones only (module docstring)
            }
            if layout is not None:
                over["takeoff_layout"] = layout
            for zone_lo in (8.0, 12.0, 16.0, 20.0, 25.0) if self.scenario == "random" else (0,):
                if self.scenario == "random":
                    over["random"] = {
                        "zone_m": [zone_lo, 30.0],
                        "obstacles_per_100m2": self._density or [1.0, 3.0],
                    }
                try:
                    env = uav_swarm_v2.parallel_env(self.scenario, **over)
                except ValueError:
                    continue
                if env.config.physics.mode != "2.5d":
                    raise ValueError("ControllerEnv: only mode '2.5d' (4-d velocity commands)")
                self._envs[key] = env
                break
        return self._envs[key]

    def observation_space(self, agent: str) -> spaces.Box:
        return self._obs_space

    def action_space(self, agent: str) -> spaces.Box:
        return self._act_space

    # ------------------------------------------------------------------ reset
    def reset(self, seed: int | None = None, options: dict | None = None):
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        elif self._rng is None:
            self._rng = np.random.default_rng()
        if len(self._options) > 1:
            self.env = self._world(*self._options[int(self._rng.integers(len(self._options)))])
        raw, _ = self.env.reset(seed=draw_train_seed(self._rng))
        self.layout = self.env.obs_layout
        b = self.brief = self.env.brief
        self._scale = (b.max_speed_mps, b.max_vz_mps, b.max_yaw_rate_rps, b.lidar_range_m)
        raw = self._take_off(raw)
        self.planner = PathPlanner(
            b.obstacles, b.zone_size, b.drone_radius_m + self.clearance_margin_m
        )
        self._raw = raw
        self._trackers: dict[str, WaypointTracker] = {}
        self._dist: dict[str, float] = {}
        self._hold: dict[str, int] = {}
        self._t = 0
        self.agents = [a for a in self.possible_agents if a in raw]
        for a in self.agents:
            self._new_goal(a)
        return {a: self._features(a) for a in self.agents}, {a: {} for a in self.agents}

    def _take_off(self, raw: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Scripted climb to the cruise altitude (the AMP's Takeoff task is not learned)."""
        alt, L = self.brief.cruise_altitude_m, self.layout
        for _ in range(200):
            z = {a: float(L.get(o, "pos")[2]) for a, o in raw.items()}
            if all(abs(alt - v) < 0.05 for v in z.values()) or not self.env.agents:
                break
            act = {
                a: np.array(
                    [0.0, 0.0, np.clip(3.0 * (alt - z[a]) / self.brief.max_vz_mps, -1, 1), 0.0],
                    np.float32,
                )
                for a in self.env.agents
            }
            raw, *_ = self.env.step(act)
        return raw

    def _draw_goal(self, agent: str, pos: np.ndarray, kind: float) -> np.ndarray:
        """One goal of the mix (``kind`` in [0, 1) picks home, near, teammate, lane or anywhere)."""
        b, rng = self.brief, self._rng
        clearance = b.drone_radius_m + self.clearance_margin_m
        u = kind
        if u < self.home_goal_prob:
            goal = np.asarray(b.takeoff_point(agent), dtype=np.float64)
        elif u < self.home_goal_prob + self.near_goal_prob:
            ang, r = rng.uniform(0, 2 * math.pi), rng.uniform(0.5, 5.0)
            goal = pos + r * np.array([math.cos(ang), math.sin(ang)])
            goal = np.clip(goal, 0.0, np.asarray(b.zone_size))
        elif (
            u < self.home_goal_prob + self.near_goal_prob + self.mate_goal_prob
            and len(self.agents) > 1
        ):
            # A point 1-3 m beyond a teammate, seen from this drone (within +-45 deg): the
            # path runs past the teammate (crossing traffic) but the goal is not on it.
            other = self.agents[int(rng.integers(len(self.agents)))]
            other = other if other != agent else self.agents[self.agents.index(agent) - 1]
            mate = self.layout.get(self._raw[other], "pos")[:2].astype(np.float64)
            off = mate - pos
            base = math.atan2(off[1], off[0]) if np.hypot(*off) > 1e-6 else 0.0
            ang = base + rng.uniform(-math.pi / 4, math.pi / 4)
            r = rng.uniform(*self.mate_goal_m)
            goal = mate + r * np.array([math.cos(ang), math.sin(ang)])
            goal = np.clip(goal, 0.0, np.asarray(b.zone_size))
        elif self.lane_goal_prob > 0 and u < (
            self.home_goal_prob + self.near_goal_prob + self.mate_goal_prob + self.lane_goal_prob
        ):
            H = float(b.zone_size[1])
            dy = rng.uniform(3.0, 10.0) * (1.0 if pos[1] < H / 2 else -1.0)
            goal = pos + np.array([rng.uniform(-0.3, 0.3), dy])
            goal = np.clip(goal, 0.0, np.asarray(b.zone_size))
        else:
            goal = sample_zone(b.zone_size, 1, rng, b.obstacles, clearance)[0]
        return project_to_free(
            goal[None, :], b.obstacles, clearance, b.zone_size, b.drone_radius_m
        )[0]

    def _new_goal(self, agent: str) -> None:
        """A new goal and its path. A goal that lands within ``min_goal_dist_m`` of the drone
        (its own takeoff point right after ReturnHome, a near or teammate goal projected back
        onto it) is re-drawn, so the arrival bonus is never paid again without a move; after
        8 tries the farthest of a few goals anywhere free is taken."""
        b, rng = self.brief, self._rng
        pos = self.layout.get(self._raw[agent], "pos")[:2].astype(np.float64)
        goal = None
        for _ in range(8):
            cand = self._draw_goal(agent, pos, rng.random())
            if float(np.hypot(*(cand - pos))) >= self.min_goal_dist_m:
                goal = cand
                break
        if goal is None:
            clearance = b.drone_radius_m + self.clearance_margin_m
            cands = sample_zone(b.zone_size, 8, rng, b.obstacles, clearance)
            cands = project_to_free(cands, b.obstacles, clearance, b.zone_size, b.drone_radius_m)
            goal = cands[int(np.argmax(np.hypot(*(cands - pos).T)))]
        path = self.planner.plan(pos, goal)
        self._trackers[agent] = tr = WaypointTracker(
            path, b.cruise_altitude_m, self.advance_radius_m
        )
        self._dist[agent] = tr.distance_to_goal(pos)
        self._hold.pop(agent, None)

    def _start_hold(self, agent: str) -> None:
        """Hold the arrival spot for 2-6 s (a station-keeping task, like the AMP's scan)."""
        pos = self.layout.get(self._raw[agent], "pos")[:2].astype(np.float64)
        self._trackers[agent] = WaypointTracker(
            np.array([pos, pos]), self.brief.cruise_altitude_m, self.advance_radius_m
        )
        self._dist[agent] = 0.0
        self._hold[agent] = self._t + int(self._rng.integers(20, 61))

    def _features(self, agent: str) -> np.ndarray:
        return controller_features(
            self._raw[agent], self.layout, self._trackers[agent], *self._scale
        )

    # ------------------------------------------------------------------ step
    def step(self, actions: dict[str, np.ndarray]):
        if not self.agents:
            raise RuntimeError("ControllerEnv.step() with no live agents; call reset()")
        L = self.layout
        cmd = {}
        for a in self.env.agents:
            yaw = float(L.get(self._raw[a], "yaw")[0])
            act = actions.get(a) if a in self.agents else None
            cmd[a] = heading_to_world(act, yaw) if act is not None else np.zeros(4, np.float32)
        raw, _, term, trunc, env_infos = self.env.step(cmd)
        self._t += 1
        obs, rew, terms, truncs, infos = {}, {}, {}, {}, {}
        crashed_any = False
        for a in self.agents:
            o = raw[a]
            self._raw[a] = o
            ev = events_of(env_infos.get(a))
            r, arrived = self._reward(a, o, ev)
            crashed = "crashed" in ev or L.flight_state(o) in ("crashed", "failed")
            crashed_any |= crashed
            rew[a] = r
            terms[a] = bool(term.get(a, False)) or crashed
            truncs[a] = bool(trunc.get(a, False)) and not terms[a]
            infos[a] = {"events": ev, "arrived": arrived, "crashed": crashed}
            if a in self._hold:
                if self._t >= self._hold[a]:
                    self._new_goal(a)
            elif arrived:
                if self.hold_prob > 0 and self._rng.random() < self.hold_prob:
                    self._start_hold(a)
                else:
                    self._new_goal(a)
            obs[a] = self._features(a)
        end = self._t >= self.episode_steps or (crashed_any and self.end_on_crash)
        for a in self.agents:
            if end and not terms[a]:
                truncs[a] = True
        self.agents = [a for a in self.agents if not (terms[a] or truncs[a])]
        if not self.agents:
            self.agents = []
        return obs, rew, terms, truncs, infos

    def _reward(self, agent: str, o: np.ndarray, events: list[str]) -> tuple[float, bool]:
        return controller_reward(self, agent, o, events)

    def close(self) -> None:
        for env in self._envs.values():
            if env is not None:
                env.close()


def make_env(env_cfg: dict[str, Any], scenario: str) -> ControllerEnv:
    """One `ControllerEnv` from the YAML ``env`` section and a scenario id."""
    kw = {k: v for k, v in env_cfg.items() if k != "scenarios"}
    if scenario != "random":
        kw.pop("random_obstacle_density", None)
    return ControllerEnv(scenario=scenario, **kw)


def make_vec_env(env_cfg: dict[str, Any], n_envs: int, seed: int):
    """``n_envs`` copies (scenarios cycled from ``env_cfg['scenarios']``) in a `ParallelVecEnv`."""
    from swarmzoo.training.vec_adapter import ParallelVecEnv

    scen = list(env_cfg.get("scenarios", ["random"]))
    if not scen:
        raise ValueError("controller env: 'scenarios' must list at least one scenario id")
    fns = [functools.partial(make_env, env_cfg, scen[i % len(scen)]) for i in range(int(n_envs))]
    venv = ParallelVecEnv(fns)
    venv.seed(seed)
    return venv
