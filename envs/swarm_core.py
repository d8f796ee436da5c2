"""The batched core of `uav_swarm_v2`: ``B`` worlds' episodes stepped together.

One `SwarmCore` holds ``B`` worlds of the same scenario. Physics (`swarmzoo.envs.batch_world`),
sensors (`swarmzoo.envs.batch_sensors`), injected faults (`swarmzoo.envs.faults`), observations,
rewards, events, the success rule and the episode bookkeeping (the flown paths:
`swarmzoo.envs.trajectories`) are arrays over ``(B, n)`` drones, computed once per step for
every world.
The PettingZoo env (`swarmzoo.envs.uav_swarm.UavSwarmEnv`) is the ``B = 1`` view of this core,
and the vector env (`swarmzoo.envs.vector_env`) the ``B``-world one; there is no second
simulator. World ``b`` draws everything from its own generator (seeded by `reset_world`), so it
plays the same episode, bit for bit, whatever the batch around it.

The core takes commands as finite ``(B, n, 4)`` float64 arrays already clipped to [-1, 1], and
the parties' messages already checked (`swarmzoo.envs.spaces`); the envs above it parse and
validate what users pass. The radio channel between the parties (`swarmzoo.envs.channel`) is
part of the core: messages sent with a step's actions reach the observations of later steps.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
from swarmzoo.envs import layout as layout_mod
from swarmzoo.envs import rewards as mission
from swarmzoo.envs.batch_sensors import BatchSensors
from swarmzoo.envs.batch_world import CRASHED, FAILED, FLYING, STATE_NAMES, BatchWorld, WorldEvents
from swarmzoo.envs.brief import MissionBrief, default_mission_points
from swarmzoo.envs.channel_port import ChannelPort
from swarmzoo.envs.config import ScenarioConfig
from swarmzoo.envs.events import EVENT_NAMES
from swarmzoo.envs.faults import FaultSchedule
from swarmzoo.envs.field_table import CHANNEL_FIELDS, STATE_DRONE_FIELDS
from swarmzoo.envs.observation_layout import FLIGHT_STATES
from swarmzoo.envs.spaces import STATE_PER_DRONE, PartySpaces
from swarmzoo.envs.trajectories import Trajectories

_ONE_HOT = np.eye(len(FLIGHT_STATES))


@dataclasses.dataclass
class StepResult:
    """What one core step produced, for every world (``(B, n)`` unless noted).

    ``live``: drones live at the start of the step (the ones rewarded); ``out``: drones of
    ``live`` crashed or failed this step; ``success``/``truncated``/``ended``: ``(B,)`` (ended:
    success, step limit, or no live drone left); ``events``: ``(B, n, len(EVENT_NAMES))`` ints
    or None on a step without events.
    """

    obs: np.ndarray
    rewards: np.ndarray
    live: np.ndarray
    out: np.ndarray
    success: np.ndarray
    truncated: np.ndarray
    ended: np.ndarray
    events: np.ndarray | None
    team: np.ndarray | None = None


class SwarmCore:
    """``B`` worlds of scenario ``cfg`` (a validated `ScenarioConfig`)."""

    def __init__(
        self,
        cfg: ScenarioConfig,
        n_worlds: int,
        sp: PartySpaces,
        record_trajectories: bool = True,
    ) -> None:
        self.cfg, ph = cfg, cfg.physics
        self.B, self.n = B, n = int(n_worlds), cfg.n_agents
        self.world = BatchWorld(B, n, ph, cfg.cruise_altitude)
        self.sensors = BatchSensors(B, n, cfg)
        self.spaces = sp
        self._low, self._high = sp.obs_low, sp.obs_high
        self._brief_camera, self._obs_layout = sp.brief_camera, sp.obs_layout
        self._obs_fields = sp.obs_layout.names
        self._chan_fields = tuple(k for k in self._obs_fields if k in CHANNEL_FIELDS)
        self.ch = sp.channel
        self.port = ChannelPort(sp, B, ph.dt, cfg.max_steps * ph.dt)
        self.channel = self.port.channel
        self._dt, self._max_steps, self._weights = ph.dt, cfg.max_steps, ph.rewards
        self._mode_2d = ph.mode == "2d"
        self._mate_range2 = float(ph.lidar_range) ** 2
        self.rngs: list[np.random.Generator | None] = [None] * B
        self.layouts: list[layout_mod.Layout | None] = [None] * B
        self.sensor_rngs: list[np.random.Generator | None] = [None] * B
        self.faults = FaultSchedule(cfg.faults, B, n)
        self.takeoff = np.zeros((B, n, 2))
        self.targets = np.zeros((B, 3))
        self.has_target = np.zeros(B, dtype=bool)
        self.steps = np.zeros(B, dtype=np.int64)
        self.target_found = np.zeros(B, dtype=bool)
        self.time_to_find = np.full(B, math.nan)
        self.success = np.zeros(B, dtype=bool)
        self.seen_target = np.zeros((B, n), dtype=bool)
        self.goal_landed = np.zeros((B, n), dtype=bool)
        self.live = np.zeros((B, n), dtype=bool)
        self.traj = Trajectories(B, n, record_trajectories)
        self.mission_points = np.zeros(B, dtype=np.int64)
        self._vis: np.ndarray | None = None
        self._random_camera = False
        self._no_out = np.zeros((B, n), dtype=bool)
        self._no_out.setflags(write=False)
        self._no_world = np.zeros(B, dtype=bool)
        self._no_world.setflags(write=False)

    # ---- reset ------------------------------------------------------------------------------

    def reset_world(self, b: int, seed: int | None = None) -> None:
        """Start a new episode in world ``b``: seed its generator with ``seed`` (an int >= 0),
        or continue it (fresh OS entropy if it was never seeded), as Gymnasium's reset does."""
        if seed is not None:
            self.rngs[b] = np.random.default_rng(seed)
        elif self.rngs[b] is None:
            self.rngs[b] = np.random.default_rng()
        rng, cfg, ph = self.rngs[b], self.cfg, self.cfg.physics
        lay_rng = rng if cfg.layout_seed is None else np.random.default_rng(cfg.layout_seed)
        lay = layout_mod.generate(cfg, lay_rng)
        self.layouts[b] = lay
        self.world.build(b, lay.zone, lay.obstacles, lay.takeoff)
        self.sensors.set_world(b, lay.zone, lay.obstacles)
        self.takeoff[b] = lay.takeoff
        self.has_target[b] = lay.target is not None
        self.targets[b] = 0.0 if lay.target is None else lay.target
        self.faults.reset_world(b, rng)
        # A camera with a detection ramp or position noise draws from its own stream, spawned
        # here (after everything else, so the default, exact camera leaves the stream as it was).
        suite = self.sensors.suites[b]
        self.sensor_rngs[b] = (
            None
            if suite.camera_is_deterministic
            else np.random.default_rng(int(rng.integers(2**63)))
        )
        self._random_camera = not suite.camera_is_deterministic  # a scenario-wide property
        # The channel's own generator: a spawn of the world's (consumes nothing of its stream).
        self.channel.reset_world(b, rng.spawn(1)[0])
        k = cfg.n_mission_points
        if k is None or cfg.random is not None:  # the rule, on the drawn zone for ``random``
            k = default_mission_points(lay.zone, lay.obstacles, ph.camera.detection_range_m)
        self.mission_points[b] = k
        self.steps[b] = 0
        self.target_found[b] = False
        self.time_to_find[b] = math.nan
        self.success[b] = False
        self.seen_target[b] = False
        self.goal_landed[b] = False
        self.live[b] = True
        self.traj.reset_world(b, self.world.pos[b])

    def brief(self, b: int, agents: tuple[str, ...]) -> MissionBrief:
        """World ``b``'s mission brief (public knowledge: no target, no seed, no scenario id)."""
        cfg, ph, lay = self.cfg, self.cfg.physics, self.layouts[b]
        return MissionBrief(
            mission=cfg.mission,
            zone_size=lay.zone,
            agents=agents,
            takeoff_points=lay.takeoff,
            obstacles=lay.obstacles,
            cruise_altitude_m=cfg.cruise_altitude,
            camera=self._brief_camera,
            dt=ph.dt,
            max_steps=cfg.max_steps,
            drone_radius_m=ph.drone_radius,
            max_speed_mps=ph.max_speed,
            max_vz_mps=ph.max_vz,
            max_yaw_rate_rps=ph.max_yaw_rate,
            max_accel_mps2=ph.max_accel,
            home_radius_m=cfg.home_radius,
            coverage_goal=cfg.coverage_goal,
            n_mission_points=int(self.mission_points[b]),
            obs_layout=self._obs_layout,
            mode=ph.mode,
            # A copy: even a policy that forces a field of its brief's model changes nothing.
            comms=dataclasses.replace(self.ch),
            station_layout=self.spaces.station_layout,
            lidar_range_m=ph.lidar_range,
        )

    # ---- step -------------------------------------------------------------------------------

    def step(
        self,
        cmd: np.ndarray,
        comm: np.ndarray | None = None,
        packets: list[list[tuple[int, list[tuple[int, bytes]]]]] | None = None,
        station_sends: bool = True,
    ) -> StepResult:
        """Advance every world one step under ``cmd`` ``(B, n, 4)`` (finite, in [-1, 1]; rows of
        drones that are out are ignored). Worlds whose episode ended must be reset first.
        ``comm`` ``(B, P, comm_dim)``: each party's broadcast vector (the station's row, if
        any, only when ``station_sends``; None: nobody sends); ``packets``: per
        world, ``[(sender party, [(dst, payload)])]`` (checked by `swarmzoo.envs.spaces`).

        Phases: sending (the channel), physics (`BatchWorld.step`), injected faults, sensing
        and delivery (`observe`), the target's first sightings, the judge (goal, landings,
        success), rewards, the events table and the episode ends."""
        live = self.live.copy()
        if comm is not None or packets:
            w = self.world
            pos3 = np.concatenate((w.pos, w.z[..., None]), axis=2)
            self.port.send(self.steps, live, pos3, comm, packets, station_sends)
        ev = self.world.step(cmd)
        self.steps += 1
        t = self.steps * self._dt
        failed = self.faults.inject(self.world, t) if self.faults.any else None
        cov_before = self.sensors.coverage_fraction().copy()
        obs = self.observe()
        new_cov = self.sensors.coverage_fraction() - cov_before
        first_det, newly_seen = self._sightings(t)
        success, goal_landed = self._judge(ev.landed)
        team = mission.team_reward(self._weights, new_cov, first_det, success)
        rew = mission.step_rewards(
            self._weights, team, ev.collisions, ev.crashed, goal_landed, (self.B, self.n)
        )
        self.traj.append(self.world.pos)
        events = _events_table(ev, failed, newly_seen, (self.B, self.n))
        truncated = self.steps >= self._max_steps
        ended = success | truncated  # every world had a live drone at the start of the step
        if ev.crashed is not None or failed is not None:
            out = (self.world.state >= CRASHED) & live
            ended |= ~np.logical_or.reduce(live & ~out, axis=1)
            self._retire(out, ended)
        else:
            out = self._no_out
            if np.count_nonzero(ended):
                self._retire(out, ended)
        return StepResult(obs, rew, live, out, success, truncated, ended, events, team)

    def _sightings(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """Target sightings of this step's camera: ``(first detection per world (B,), drones
        seeing it for the first time (B, n) or None)``."""
        vis = self._vis
        if vis is None or not np.count_nonzero(vis):
            return self._no_world, None
        any_vis = np.logical_or.reduce(vis, axis=1)
        first_det = any_vis & ~self.target_found
        self.time_to_find[first_det] = t[first_det]
        self.target_found |= any_vis
        newly_seen = vis & ~self.seen_target
        self.seen_target |= vis
        return first_det, newly_seen

    def _judge(self, landed: np.ndarray | None) -> tuple[np.ndarray, np.ndarray | None]:
        """``(success (B,), drones parked where the mission wants them for the first time)``."""
        cfg = self.cfg
        goal = mission.goal_met(
            cfg.mission, self.target_found, self.sensors.coverage_fraction(), cfg.coverage_goal
        )
        success, goal_landed = self._no_world, None
        if np.count_nonzero(goal):
            goal_landed = self._landed_goal(landed, goal)
            success = goal & mission.success(
                self.world, cfg.mission, self._mode_2d, self.takeoff, cfg.home_radius
            )
        self.success[:] = success
        return success, goal_landed

    def _retire(self, out: np.ndarray, ended: np.ndarray) -> None:
        """Drones out this step, and every live drone of a world whose episode ended, leave."""
        gone = out | (ended[:, None] & self.live)
        if np.count_nonzero(gone):
            b, i = np.nonzero(gone)
            self.traj.leave(b, i)
            self.live &= ~gone

    def _landed_goal(self, landed: np.ndarray | None, goal: np.ndarray) -> np.ndarray | None:
        """Drones parked where the mission wants them for the first time (goal already met)."""
        w, cfg = self.world, self.cfg
        if self._mode_2d:
            landed = mission.parked(w, True)
        elif landed is None:
            return None
        if cfg.mission == "find_target":
            landed = landed & mission.at_home(w.pos, self.takeoff, cfg.home_radius)
        new = landed & ~self.goal_landed & self.live & goal[:, None]
        self.goal_landed |= new
        return new

    # ---- observations -----------------------------------------------------------------------

    def observe(self, ix: np.ndarray | None = None) -> np.ndarray:
        """``(b, n, obs_dim)`` float32 observations of every drone (`ObsLayout`) of worlds
        ``ix`` (all when None). Observing marks coverage and, with a random camera, draws."""
        w, s, n = self.world, self.sensors, self.n
        sel = slice(None) if ix is None else ix
        pos, yaw, flying, state = w.pos[sel], w.yaw[sel], w.flying[sel], w.state[sel]
        B = len(pos)
        pos3 = np.concatenate((pos, w.z[sel][..., None]), axis=2)
        lidar = s.lidar(pos, yaw, flying, ix)
        vis = rel = None
        has_target, targets = self.has_target[sel], self.targets[sel]
        if np.count_nonzero(has_target):
            if not self._random_camera:  # the default camera: exact, no draw
                vis = s.target_visible(pos3, yaw, flying, targets, has_target, ix)
            else:
                worlds = np.arange(self.B) if ix is None else np.asarray(ix)
                vis, rel = np.zeros((B, n), dtype=bool), np.zeros((B, n, 3))
                for j in np.flatnonzero(has_target).tolist():
                    vis[j], rel[j] = s.suites[worlds[j]].target_observation(
                        pos3[j], yaw[j], targets[j], flying[j], rng=self.sensor_rngs[worlds[j]]
                    )
        self._vis = vis
        if np.count_nonzero(w.n_landed[sel] < n):
            s.update_coverage(pos, yaw, flying, ix)
        mates = s.nearest_teammates(pos3, state <= FLYING, ix)
        # A proximity sensor: teammates beyond its range (the lidar's) are not reported.
        d2 = np.einsum("...k,...k->...", mates[..., :3], mates[..., :3])
        far = d2 > self._mate_range2
        if np.count_nonzero(far):
            mates[far] = 0.0
        tgt = np.zeros((B, n, 4))
        if vis is not None and np.count_nonzero(vis):
            seen = np.logical_or.reduce(vis, axis=1)
            tgt[:, :, 0] = vis
            if rel is None:
                rel = targets[:, None, :] - pos3
                rel[~vis] = 0.0
            tgt[seen, :, 1:] = rel[seen]
        el = np.empty((B, n, 1))
        el[...] = (self.steps[sel] * self._dt)[:, None, None]
        chan = self.port.observe(self.steps, self.live, ix, B)
        parts = {
            "pos": (pos3,),
            "yaw": (yaw[..., None],),
            "vel": (w.vel[sel], w.vz[sel][..., None]),
            "yaw_rate": (w.yaw_rate[sel][..., None],),
            "flight_state": (_ONE_HOT[state],),
            "lidar": (lidar,),
            "teammates": (mates.reshape(B, n, -1),),
            "target": (tgt,),
            "elapsed": (el,),
            **{k: (c,) for k, c in zip(self._chan_fields, chan)},
        }
        # In the field table's order (`ObsLayout`, from `swarmzoo.envs.field_table`).
        o = np.concatenate(
            [p for k in self._obs_fields for p in parts[k]], axis=2, dtype=np.float32
        )
        np.minimum(o, self._high, out=o)
        np.maximum(o, self._low, out=o)
        return o

    @property
    def station_obs(self) -> np.ndarray | None:
        """``(B, station_obs_dim)``: the station's observation of the last `observe` (None
        without a station)."""
        return self.port.station_obs

    # ---- read-outs --------------------------------------------------------------------------

    def coverage_fraction(self, b: int) -> float:
        return float(self.sensors.coverage_fraction()[b])

    def metrics(self, b: int) -> dict[str, Any]:
        """World ``b``'s team metrics so far."""
        w = self.world
        state = w.state[b]
        crashed = int(np.count_nonzero(state == CRASHED))
        failed = int(np.count_nonzero(state == FAILED))
        return {
            "time_s": int(self.steps[b]) * self._dt,
            "coverage": self.coverage_fraction(b),
            "target_found": bool(self.target_found[b]),
            "time_to_find_s": float(self.time_to_find[b]),
            "success": bool(self.success[b]),
            "collisions": int(w.total_collisions[b]),
            "path_length_m": float(w.path_length[b].sum()),
            "drones_lost": crashed + failed,
            "drones_crashed": crashed,
            "drones_failed": failed,
        }

    def state(
        self, layout: dict[str, slice], size: int, low: np.ndarray, high: np.ndarray
    ) -> np.ndarray:
        """``(B, state_dim)`` float32 global states (see `swarmzoo.envs.uav_swarm.state_layout`)."""
        w, B, n = self.world, self.B, self.n
        parts = {
            "pos": (w.pos, w.z[..., None]),
            "yaw": (w.yaw[..., None],),
            "vel": (w.vel, w.vz[..., None]),
            "flight_state": (_ONE_HOT[w.state],),
        }
        per = np.concatenate([p for k in STATE_DRONE_FIELDS for p in parts[k]], axis=2)
        out = np.zeros((B, size), dtype=np.float64)
        out[:, : n * STATE_PER_DRONE] = per.reshape(B, -1)
        out[:, layout["elapsed_frac"]] = (self.steps / self._max_steps)[:, None]
        out[:, layout["coverage"]] = self.sensors.coverage_fraction()[:, None]
        out[:, layout["target_found"]] = self.target_found[:, None]
        out[:, layout["target_present"]] = self.has_target[:, None]
        out[:, layout["target_xyz"]] = np.where(self.has_target[:, None], self.targets, 0.0)
        return np.clip(out, low, high).astype(np.float32)

    def snapshot(self, b: int, agents: list[str]) -> dict[str, Any]:
        """World ``b``'s privileged state (metrics and rendering only, never for policies)."""
        w, s, lay, ph = self.world, self.sensors, self.layouts[b], self.cfg.physics
        return {
            "zone_size": lay.zone,
            "obstacles": lay.obstacles.copy(),
            "positions": np.column_stack((w.pos[b], w.z[b])),
            "yaws": w.yaw[b].copy(),
            "flight_states": [STATE_NAMES[i] for i in w.state[b].tolist()],
            "trajectories": self.traj.paths(b),
            "coverage": s.coverage(b).copy(),
            "free_mask": s.suites[b].free_mask.copy(),
            "cell_size": s.cell_size,
            "target": None if lay.target is None else lay.target.copy(),
            "target_found": bool(self.target_found[b]),
            "takeoff_points": lay.takeoff.copy(),
            "camera_hfov": ph.camera.hfov_rad,
            "camera_range": float(s.detection_range),
            "drone_radius": ph.drone_radius,
            "time_s": int(self.steps[b]) * ph.dt,
            "agents": list(agents),
        }


def _events_table(
    ev: WorldEvents,
    failed: np.ndarray | None,
    newly_seen: np.ndarray | None,
    shape: tuple[int, int],
) -> np.ndarray | None:
    """``(B, n, len(EVENT_NAMES))`` ints of this step's events, or None on a step without any."""
    cols = (ev.took_off, ev.landed, ev.collisions, ev.crashed, failed, newly_seen)
    if all(c is None for c in cols):
        return None
    events = np.zeros((*shape, len(EVENT_NAMES)), dtype=np.int64)
    for k, arr in enumerate(cols):
        if arr is not None:
            events[..., k] = arr
    return events
