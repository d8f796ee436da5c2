"""``uav_swarm_v2.vector_env``: ``B`` worlds of one scenario stepped together, as arrays.

The batched view of the core (`swarmzoo.envs.swarm_core.SwarmCore`) that the PettingZoo env is
the one-world view of, in the style of Gymnasium 1.x vector envs and VMAS::

    venv = uav_swarm_v2.vector_env("explore_20x30", num_envs=1024)
    obs, infos = venv.reset(seed=0)                 # (B, n, obs_dim) float32
    obs, rew, term, trunc, infos = venv.step(act)   # act (B, n, act_dim); rew/term/trunc (B, n)
    venv.active                                     # (B, n) bool: drones live now
    venv.state()                                    # (B, state_dim) float32, training only

**Seeds.** ``reset(seed=s)`` with an int seeds world ``b`` with ``s + b``; a list/array of ``B``
ints seeds each world; None continues each world's generator (fresh OS entropy if never
seeded). World ``b`` reset with seed ``s_b`` plays, bit for bit, the episode that
``parallel_env`` reset with ``s_b`` plays under the same actions, and its automatic resets
continue its own generator exactly as ``parallel_env.reset()`` without a seed does.

**Rows and deaths.** Row ``[b, i]`` is drone ``uav_i`` of world ``b``. A drone live at the start
of a step gets what ``parallel_env`` gives that agent: its observation, reward, termination
(crashed, failed, or the mission succeeded) and truncation (step limit). A drone that is out
(``active`` False at the start of the step) has its actions ignored (any values, NaN too) and
reads an all-zero observation, reward 0, terminated and truncated False.

**Autoreset** (``autoreset_mode``, Gymnasium's names): ``"same_step"`` (default) — a world whose
episode ends (success, step limit, or no live drone left) is reset within the same ``step``
call: the returned observations of that world are the new episode's first ones, and
``infos["final_obs"]`` ``(B, n, obs_dim)`` / ``infos["final_state"]`` ``(B, state_dim)`` hold
the finished episode's last observation / global state (masked by ``infos["_final_obs"]``,
``(B,)`` bool), ``infos["final_metrics"]`` its team metrics (a dict of ``(B,)`` float arrays,
NaN for worlds that did not end; `swarmzoo.envs.uav_swarm.UavSwarmEnv.episode_metrics`' keys)
and ``infos["final_active"]`` the rows that were live when it ended. ``"disabled"`` — ended
worlds wait for `reset_worlds` (as TorchRL collectors do); stepping while one waits raises
RuntimeError. Gymnasium's ``next_step`` mode is not offered: every world advances on every
call. Every step's infos also hold ``"events"``, ``(B, n, len(EVENT_NAMES))`` ints
(`swarmzoo.envs.events`), and ``"ended"`` ``(B,)`` bool.

**The station and the channel.** Rows are drones only. With the ground station (the default,
``station="party"``) ``infos["station_obs"]`` ``(B, station_obs_dim)`` is its observation after
every ``reset`` and ``step`` (``infos["final_station_obs"]`` the finished episodes' last one,
masked like ``final_obs``; ``infos["station_reward"]`` its reward; ``venv.station_obs`` the
current ones, after `reset_worlds` too), and ``step(actions, station_actions=...)`` takes its
``(B, station_act_dim)`` actions; without ``station_actions`` the station sends nothing that
step. A drone's action row holds its ``comm`` vector and ``packets`` outbox where the scenario
has them (`swarmzoo.envs.observation_layout.ActionLayout`, ``venv.act_layout``), and its
observation row what the channel delivered to it, exactly as in ``parallel_env``.

Actions: an array-like of shape ``(B, n, act_dim)`` (4: vx, vy, vz, yaw rate; 3 in 2D mode)
of real numbers; finite values are clipped to [-1, 1]; a wrong shape, a non-numeric dtype or a
NaN/inf in a live drone's row raises ValueError naming the world and drone.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces
from swarmzoo.envs.channel import STATION
from swarmzoo.envs.events import EVENT_NAMES
from swarmzoo.envs.scenario_registry import load_scenario
from swarmzoo.envs.spaces import build_spaces, parse_outbox
from swarmzoo.envs.swarm_core import SwarmCore
from swarmzoo.envs.validation import short

AUTORESET_MODES = ("same_step", "disabled")
METRIC_NAMES = (
    "time_s",
    "coverage",
    "target_found",
    "time_to_find_s",
    "success",
    "collisions",
    "path_length_m",
    "drones_lost",
    "drones_crashed",
    "drones_failed",
)


def _field(layout: Any, row: np.ndarray) -> str:
    """The name of the field of ``layout`` holding ``row``'s first non-finite value."""
    c = int(np.flatnonzero(~np.isfinite(row))[0])
    return next(k for k, s in layout.slices.items() if s.start <= c < s.stop)


class UavSwarmVectorEnv:
    """``num_envs`` worlds of one scenario (see the module docstring)."""

    metadata: ClassVar[dict[str, Any]] = {
        "name": "uav_swarm_v2_vector",
        "autoreset_mode": "same_step",
    }

    def __init__(
        self,
        scenario: Any = "explore_20x30",
        num_envs: int = 1,
        autoreset_mode: str = "same_step",
        record_trajectories: bool = False,
        **overrides: Any,
    ) -> None:
        if (
            isinstance(num_envs, bool)
            or not isinstance(num_envs, (int, np.integer))
            or num_envs < 1
        ):
            raise ValueError(f"num_envs: must be an int >= 1, got {num_envs!r}")
        if autoreset_mode not in AUTORESET_MODES:
            raise ValueError(
                f"autoreset_mode: {autoreset_mode!r} is not one of {list(AUTORESET_MODES)}"
            )
        self.config = cfg = load_scenario(scenario, **overrides)
        self.spaces = sp = build_spaces(cfg)
        self.num_envs = B = int(num_envs)
        self.n_agents = n = cfg.n_agents
        self.possible_agents = sp.agents[:n]
        self.has_station = sp.station_layout is not None
        self.autoreset_mode = autoreset_mode
        self.render_mode = None
        self.metadata = dict(self.metadata, autoreset_mode=autoreset_mode)
        self.obs_layout = sp.obs_layout
        self.act_layout = sp.act_layout
        self.station_layout = sp.station_layout
        self.state_layout = sp.state_layout
        self.single_observation_space = sp.observation_space()
        self.single_action_space = sp.action_space()
        self.state_space = sp.state_space()
        self.obs_dim = self.single_observation_space.shape[0]
        self.act_dim = self.single_action_space.shape[0]
        self.state_dim = self.state_space.shape[0]
        so, sa = self.single_observation_space, self.single_action_space
        self.observation_space = spaces.Box(
            np.broadcast_to(so.low, (B, n, self.obs_dim)),
            np.broadcast_to(so.high, (B, n, self.obs_dim)),
            dtype=np.float32,
        )
        self.action_space = spaces.Box(
            np.broadcast_to(sa.low, (B, n, self.act_dim)),
            np.broadcast_to(sa.high, (B, n, self.act_dim)),
            dtype=np.float32,
        )
        if self.has_station:
            self.single_station_observation_space = sp.observation_space(station=True)
            self.single_station_action_space = sp.action_space(station=True)
        self._move_dim = sp.act_layout.slices["move"].stop
        self._core = SwarmCore(cfg, B, sp, record_trajectories=record_trajectories)
        self._cmd = np.zeros((B, n, 4))
        self._waiting = np.zeros(B, dtype=bool)
        self._started = False

    # ---- reset ------------------------------------------------------------------------------

    def _seeds(self, seed: Any, count: int, what: str) -> list[int | None]:
        if seed is None:
            return [None] * count
        if isinstance(seed, (int, np.integer)) and not isinstance(seed, (bool, np.bool_)):
            if seed < 0:
                raise ValueError(f"{what}: seed must be >= 0, got {seed!r}")
            return [int(seed) + k for k in range(count)]
        try:
            seeds = list(seed)
        except TypeError:
            raise ValueError(
                f"{what}: seed must be None, an int >= 0 or a sequence of {count} "
                f"ints, got {type(seed).__name__}"
            ) from None
        if len(seeds) != count:
            raise ValueError(f"{what}: got {len(seeds)} seeds for {count} worlds")
        for s in seeds:
            if isinstance(s, (bool, np.bool_)) or not isinstance(s, (int, np.integer)) or s < 0:
                raise ValueError(f"{what}: every seed must be an int >= 0, got {s!r}")
        return [int(s) for s in seeds]

    def reset(
        self, seed: Any = None, options: dict | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset every world; returns ``(obs (B, n, obs_dim), infos)``. ``options`` (none are
        defined) must be None."""
        if options is not None:
            raise ValueError(f"reset: no options are defined, got {options!r}")
        for b, s in enumerate(self._seeds(seed, self.num_envs, "reset")):
            self._core.reset_world(b, s)
        self._waiting[:] = False
        self._started = True
        obs = self._core.observe()
        self._last_obs = obs.copy()
        infos: dict[str, Any] = {
            "events": np.zeros((self.num_envs, self.n_agents, len(EVENT_NAMES)), dtype=np.int64)
        }
        if self.has_station:
            infos["station_obs"] = self._core.station_obs.copy()
        return obs, infos

    def reset_worlds(self, worlds: Any, seed: Any = None) -> np.ndarray:
        """Reset the worlds selected by ``worlds`` (a ``(B,)`` bool mask or indices); ``seed``:
        None (continue their generators), an int or one int per selected world. Returns the
        full ``(B, n, obs_dim)`` observations (the other worlds' rows are their current ones,
        zeros for drones that are out)."""
        self._need_reset("reset_worlds")
        idx = self._world_indices(worlds)
        for b, s in zip(idx.tolist(), self._seeds(seed, len(idx), "reset_worlds")):
            self._core.reset_world(b, s)
            self._waiting[b] = False
        obs = self._core.observe(idx) if idx.size else None
        out = self._last_obs
        if obs is not None:
            out[idx] = obs
        return out.copy()

    def _world_indices(self, worlds: Any) -> np.ndarray:
        a = np.asarray(worlds)
        if a.size == 0:
            return np.zeros(0, dtype=np.intp)
        if a.dtype == bool:
            if a.shape != (self.num_envs,):
                raise ValueError(
                    f"reset_worlds: a mask must have shape ({self.num_envs},), got {a.shape}"
                )
            return np.flatnonzero(a)
        if a.dtype.kind not in "iu" or a.ndim > 1:
            raise ValueError(f"reset_worlds: expected a bool mask or world indices, got {worlds!r}")
        a = a.reshape(-1)
        if a.size and (a.min() < 0 or a.max() >= self.num_envs):
            raise ValueError(f"reset_worlds: world index out of range [0, {self.num_envs})")
        return np.unique(a)

    def _need_reset(self, what: str) -> None:
        if not self._started:
            raise RuntimeError(f"{what}() called before reset(); call reset() first")

    # ---- step -------------------------------------------------------------------------------

    @property
    def active(self) -> np.ndarray:
        """``(B, n)`` bool: drones live now (they act at the next step)."""
        return self._core.live.copy()

    @property
    def station_obs(self) -> np.ndarray:
        """``(B, station_obs_dim)``: the station's observations now (after `reset_worlds` too)."""
        self._need_reset("station_obs")
        if not self.has_station:
            raise AttributeError("station_obs: this env has no station (station='none')")
        return self._core.station_obs.copy()

    def _array(self, actions: Any, shape: tuple[int, ...], what: str, dims: str) -> np.ndarray:
        try:
            a = np.asarray(actions)
        except Exception as e:  # noqa: BLE001 - any conversion failure is a bad action
            raise ValueError(f"{what}: cannot convert to an array ({e})") from None
        if a.dtype.kind not in "iuf":
            raise ValueError(f"{what}: expected real numbers, got dtype {a.dtype}")
        if a.shape != shape:
            raise ValueError(f"{what}: expected shape {shape} ({dims}), got {a.shape}")
        return a.astype(np.float64)

    def _parse(self, actions: Any, station_actions: Any) -> tuple:
        B, n, k = self.num_envs, self.n_agents, self.act_dim
        a = self._array(actions, (B, n, k), "actions", "worlds, drones, act_dim")
        live = self._core.live
        bad = ~np.isfinite(a).all(axis=2) & live
        if bad.any():
            b, i = (int(v[0]) for v in np.nonzero(bad))
            raise ValueError(
                f"actions[{b}, {i}] (world {b}, uav_{i}): NaN or inf in field "
                f"{_field(self.act_layout, a[b, i])!r} of {short(a[b, i])}; actions of live "
                "drones must be finite"
            )
        a[~live] = 0.0
        ch, A, m = self.spaces.channel, self.act_layout, self._move_dim
        mv = a[..., :m]
        np.clip(mv, -1.0, 1.0, out=mv)
        st = None
        if station_actions is not None:
            if not self.has_station:
                raise ValueError("station_actions: this env has no station (station='none')")
            sk = self.single_station_action_space.shape[0]
            st = self._array(station_actions, (B, sk), "station_actions", "worlds, station_act_dim")
            if not np.isfinite(st).all():
                b = int(np.flatnonzero(~np.isfinite(st).all(axis=1))[0])
                raise ValueError(
                    f"station_actions[{b}] (world {b}, {STATION}): NaN or inf in field "
                    f"{_field(self.station_layout_act, st[b])!r} of {short(st[b])}; actions "
                    "must be finite"
                )
        comm = packets = None
        if ch.comm_dim:
            comm = np.zeros((B, self.spaces.n_parties, ch.comm_dim))
            comm[:, :n] = np.clip(a[..., A.slices["comm"]], -1.0, 1.0)
            if st is not None:
                comm[:, n] = np.clip(st[:, self.station_layout_act.slices["comm"]], -1.0, 1.0)
        if ch.packets:
            packets = self._packets(a, st, live)
        if m == 4 and k == 4:
            return a, comm, packets, st is not None
        cmd = self._cmd
        if m == 4:
            cmd[:] = mv
        else:
            cmd[..., 0:2] = mv[..., 0:2]
            cmd[..., 3] = mv[..., 2]
        return cmd, comm, packets, st is not None

    @property
    def station_layout_act(self):
        return self.spaces.station_act_layout

    def _packets(self, a: np.ndarray, st: np.ndarray | None, live: np.ndarray) -> list:
        ch, P, n = self.spaces.channel, self.spaces.n_parties, self.n_agents
        s = self.act_layout.slices["packets"]
        out = []
        for b in range(self.num_envs):
            sends = []
            for i in np.flatnonzero(live[b]).tolist():
                pk = parse_outbox(a[b, i, s], f"{b}, uav_{i}", ch, P)
                if pk:
                    sends.append((i, pk))
            if st is not None:
                ss = self.station_layout_act.slices["packets"]
                pk = parse_outbox(st[b, ss], f"{b}, {STATION}", ch, P, station=True)
                if pk:
                    sends.append((n, pk))
            out.append(sends)
        return out

    def step(
        self, actions: Any, station_actions: Any = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        self._need_reset("step")
        if self._waiting.any():
            raise RuntimeError(
                f"step(): worlds {np.flatnonzero(self._waiting)[:8].tolist()} "
                "ended and wait for reset_worlds() (autoreset_mode='disabled')"
            )
        core = self._core
        cmd, comm, packets, st_sends = self._parse(actions, station_actions)
        r = core.step(cmd, comm, packets, station_sends=st_sends)
        live = r.live
        obs = r.obs
        obs[~live] = 0.0
        rew = np.where(live, r.rewards, 0.0)
        term = live & (r.out | r.success[:, None])
        trunc = live & ~term & r.truncated[:, None]
        events = (
            np.zeros((self.num_envs, self.n_agents, len(EVENT_NAMES)), dtype=np.int64)
            if r.events is None
            else np.where(live[..., None], r.events, 0)
        )
        infos: dict[str, Any] = {"events": events, "ended": r.ended.copy()}
        if self.has_station:
            infos["station_reward"] = r.team.copy()
        ended = np.flatnonzero(r.ended)
        if ended.size and self.autoreset_mode == "same_step":
            infos["final_obs"] = np.zeros_like(obs)
            infos["final_obs"][ended] = obs[ended]
            infos["_final_obs"] = r.ended.copy()
            infos["final_state"] = np.zeros((self.num_envs, self.state_dim), dtype=np.float32)
            infos["final_state"][ended] = self.state()[ended]
            infos["final_active"] = np.zeros_like(live)
            infos["final_active"][ended] = live[ended]
            metrics = {k: np.full(self.num_envs, np.nan) for k in METRIC_NAMES}
            for b in ended.tolist():
                for k_, v in core.metrics(b).items():
                    metrics[k_][b] = float(v)
            infos["final_metrics"] = metrics
            infos["_final_metrics"] = r.ended.copy()
            for b in ended.tolist():
                core.reset_world(b)
            if self.has_station:
                infos["final_station_obs"] = np.zeros_like(core.station_obs)
                infos["final_station_obs"][ended] = core.station_obs[ended]
            obs[ended] = core.observe(ended)
        elif ended.size:
            self._waiting[ended] = True
        self._last_obs = obs
        if self.has_station:
            infos["station_obs"] = core.station_obs.copy()
        return obs, rew, term, trunc, infos

    # ---- read-outs --------------------------------------------------------------------------

    def state(self) -> np.ndarray:
        """``(B, state_dim)`` global states (training-time only; see `UavSwarmEnv.state`)."""
        self._need_reset("state")
        S, sp = self.state_layout, self.state_space
        return self._core.state(S, S.size, sp.low, sp.high)

    def episode_metrics(self, b: int) -> dict[str, Any]:
        """World ``b``'s team metrics so far."""
        self._need_reset("episode_metrics")
        return self._core.metrics(int(b))

    def brief(self, b: int):
        """World ``b``'s `MissionBrief` (public knowledge: no target, seed or scenario id)."""
        self._need_reset("brief")
        return self._core.brief(int(b), tuple(self.possible_agents))

    def snapshot(self, b: int) -> dict[str, Any]:
        """World ``b``'s privileged state (metrics and rendering only)."""
        self._need_reset("snapshot")
        return self._core.snapshot(int(b), self.possible_agents)

    def close(self) -> None:
        pass

    def __repr__(self) -> str:
        return (
            f"UavSwarmVectorEnv({self.config.id!r}, num_envs={self.num_envs}, "
            f"n_agents={self.n_agents}, autoreset_mode={self.autoreset_mode!r})"
        )
