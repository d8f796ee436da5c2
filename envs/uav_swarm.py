"""The PettingZoo parallel env of swarmzoo (`swarmzoo.envs.uav_swarm_v2`)."""

from __future__ import annotations

import copy
from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv
from swarmzoo.envs.batch_world import WorldView
from swarmzoo.envs.brief import MissionBrief
from swarmzoo.envs.channel import STATION, ChannelStats
from swarmzoo.envs.config import ScenarioConfig
from swarmzoo.envs.events import party_infos
from swarmzoo.envs.party_actions import PartyActions
from swarmzoo.envs.scenario_registry import load_scenario
from swarmzoo.envs.spaces import build_spaces
from swarmzoo.envs.swarm_core import SwarmCore


class UavSwarmEnv(ParallelEnv):
    """UAV swarm mission env (PettingZoo ``ParallelEnv``), ``uav_swarm_v2``.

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

    **Agents (parties)**: the drones ``uav_0 ... uav_{N-1}`` and the ground station ``gcs``
    (`swarmzoo.envs.channel.STATION`), last in ``possible_agents``. The station is a party as in
    the paper, where the Global Mission Planner runs on a ground computer and talks to every
    drone over Wi-Fi: it flies nothing, never crashes, observes only its clock and what it
    received, and acts only by sending. ``station="none"`` leaves it out (drones talk only to
    each other), for training set-ups that want drones only; the registered scenarios keep it.
    A crashed or failed drone terminates and leaves ``env.agents``; success terminates all (the
    station too); the step limit truncates all; with no drone left the station terminates.
    ``env.drones`` lists the drone names, ``env.live_drones`` the drones in ``env.agents``.

    **The channel** (`swarmzoo.envs.channel`): every message between parties is part of the
    sender's action and reaches the receiver's observation through the env, after the scenario's
    latency (``comms_latency_s`` plus uniform ``comms_jitter_s``), dropped with
    ``comms_loss_prob``, drone <-> drone within ``comms_range_m`` (None: unlimited; the station
    reaches the whole zone), at most ``comms_slots`` messages per party per step of at most
    ``comms_packet_bytes`` bytes, FIFO per link, all drawn from a generator the env spawns at
    reset. Two payloads: ``comm_dim=K`` floats every drone (and the station) broadcasts each step,
    and, with ``packets=True``, addressed byte packets (the scripted planners' codec,
    `swarmzoo.planners.codec`). ``brief.comms`` describes the channel; no value a policy holds
    changes what the env does. ``env.channel_stats()`` counts what it carried (privileged).

    **Action space** (`ActionLayout`, ``env.act_layout``): a drone's ``move`` command, then its
    ``comm`` vector (``comm_dim`` floats in [-1, 1]) and its ``packets`` outbox (``comms_slots``
    x (destination party index or the number of parties for a broadcast, length, bytes); length
    0 = no packet; values are read as their floor) where the env has them; the station's action
    is ``comm`` and ``packets`` only (``Box`` of shape ``(0,)`` without them: its action may then
    be left out). ``move`` is ``Box(-1, 1, (4,), float32)`` = normalised world-frame
    ``[vx, vy, vz, yaw_rate]`` scaled by ``max_speed`` (1 m/s), ``max_vz`` (0.7 m/s),
    ``max_yaw_rate`` (pi/2 rad/s); in ``mode="2d"`` ``(3,)`` = ``[vx, vy, yaw_rate]``. The
    horizontal command's norm is clipped to ``max_speed`` and tracked with ``max_accel``
    (2 m/s^2). Each action is a real numpy array (int or float dtype, or an ``__array__`` object
    such as a CPU tensor) or a list/tuple of real numbers; out-of-range finite values are
    clipped to [-1, 1]; strings (numeric ones too), bools, complex numbers, other objects, ints
    beyond the float range, NaN/inf (named by field), a wrong shape, a missing action of a live
    agent, an unknown agent name, and a malformed packet (a destination that is no party, a
    length beyond ``comms_packet_bytes``, a byte outside [0, 255]) raise ValueError naming the
    agent and the field (`swarmzoo.envs.party_actions`); ``actions`` that is not a dict raises
    TypeError. Actions for agents that already terminated are ignored, so
    a policy may act on the last observation dict it was given. A landed drone takes off when
    commanded vz > 0 and ignores the other components; a flying drone lands when it reaches
    z = 0 with horizontal speed <= ``land_speed`` (0.2 m/s).

    **Observation space**: ``Box(float32)`` per agent of *onboard* quantities only, layout
    `ObsLayout` (``env.obs_layout``, also ``brief.obs_layout``); SI units, world frame; values
    are clipped to the bounds below. Team knowledge (coverage, who found the target) is not
    observed: it travels only through the env's channel, into the ``comm`` and ``packets``
    fields. Teammates farther than ``lidar_range`` are not reported (a proximity sensor).

    Observation fields, in order (the rows of the field table `swarmzoo.envs.field_table`, which
    the env reads; docs/observations.md lists the state and action fields too). ``K`` =
    ``lidar_rays``, 16 by default; ``M`` = ``n_teammates``, 3 by default, giving 45 values;
    ``W x H`` the largest zone the scenario draws (``env.config.largest_zone``: the zone; with
    ``random`` a square, its side the largest of the zone's sides and the range's upper end),
    ``z_max`` = ``max_altitude`` (3 m),
    ``T = max_steps * dt``; ``C`` other parties, ``D`` = ``comm_dim``, ``S`` = ``comms_slots``,
    ``P`` = ``comms_packet_bytes``:

    ================  ===========  =====  ========================================================
    field             size         units  range
    ================  ===========  =====  ========================================================
    ``pos``           3            m      x in [0, W], y in [0, H], z in [0, z_max]
    ``yaw``           1            rad    [-pi, pi]; 0 = +x, counter-clockwise
    ``vel``           3            m/s    vx, vy in +-2 ``max_speed`` (+-2); vz in +-2 ``max_vz``
                                          (+-1.4)
    ``yaw_rate``      1            rad/s  +- ``max_yaw_rate`` (+-pi/2)
    ``flight_state``  4            --     one-hot {0, 1}: landed, flying, crashed, failed
    ``lidar``         K            m      [0, ``lidar_range``] (4 m); ``lidar_range`` = no hit
    ``teammates``     4 x M        m, --  per nearest teammate dx in +-W, dy in +-H, dz in
                                          +-z_max, valid {0, 1}; zero rows when fewer are within
                                          range
    ``target``        4            --, m  visible {0, 1}, dx in +-W, dy in +-H, dz in +-z_max
                                          (zeros when the camera does not see it this step)
    ``elapsed``       1            s      [0, T]
    ``comm``          C x (D + 3)  --     with ``comm_dim`` D > 0: one slot per other party (C =
                                          parties - 1, in party index order): payload in [-1, 1]^D
                                          (the newest delivered from it), sender index, age in
                                          [0, T] s, valid {0, 1}; zeros until a first message
                                          arrives
    ``packets``       S x (4 + P)  --     with ``packets``: S delivered packets, oldest first:
                                          valid {0, 1}, sender index, age (s), length in [0, P],
                                          then P = ``comms_packet_bytes`` bytes in [0, 255]
    ================  ===========  =====  ========================================================

    The station's observation (`StationLayout`, ``env.station_layout``, also
    ``brief.station_layout``) is ``elapsed``, ``comm`` (one slot per drone) and ``packets``.

    **Global state** (``state()``, ``state_space``; for centralised training only, e.g. a MAPPO
    critic, never for a policy acting in evaluation): per drone (all ``possible_agents``, in
    order; not the station) pos(3), yaw(1), vel(3), flight_state one-hot(4); then elapsed fraction
    ``t / (max_steps dt)``, team coverage fraction, target found (0/1), target present (0/1),
    target x, y, z (zeros without a target). Layout: `state_layout` (its fields:
    docs/observations.md). Drones start landed on their takeoff points facing +y (yaw pi/2);
    in 2D mode flying at ``cruise_altitude``.

    **Rewards** (`swarmzoo.envs.rewards`, weights ``rewards=RewardWeights(...)``): team term
    ``10 x new coverage fraction + 10 on first detection + 10 on success``; individual
    ``+1`` landing where the mission wants it after the goal, ``-1`` per collision, ``-5`` on a
    crash, ``-0.01`` per step. Only agents live at the start of the step are rewarded. The
    station receives the team term alone.

    **Success** (terminates all): Find Target = target detected by someone and every drone
    landed within ``home_radius`` of its takeoff point; Explore = coverage of the free area
    >= ``coverage_goal`` and every drone landed. Only drones taken out by an injected fault
    (``faults``) are excused; a drone crashed by a collision fails the mission (the episode runs
    on to the step limit, without success). In 2D mode (no landing) "landed" reads "stopped":
    horizontal speed <= ``land_speed``.

    **Collisions** (``collision_mode``): ``"crash"`` (default) — any contact with an obstacle,
    a wall or another drone at overlapping altitude (|dz| < 0.4 m, a landed drone included:
    descending onto it or hovering in its hull) crashes the drone(s); ``"penalty"`` — counted
    and penalised, the drone keeps flying.

    **Infos** per live drone (the station's info is empty): this step's events only, as ints
    (`swarmzoo.envs.events`):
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
    target and zone, fault times; the channel's generator is spawned from it); ``reset()`` without a seed continues that generator (fresh OS
    entropy if never seeded), as in Gymnasium. No reset ``options`` are defined; any given are
    ignored. ``snapshot()``, ``episode_metrics()`` and ``render()`` before the first reset raise
    RuntimeError.

    **Copying**: before the first reset the env pickles and (deep-)copies as its config (a fresh
    env); after it, copying raises TypeError (pymunk's C objects): give workers a constructor
    (``functools.partial(uav_swarm_v2.parallel_env, scenario, **overrides)``).

    **Limits** (bad input is a ValueError naming the field, within a second): see the budgets in
    `swarmzoo.envs.config` (grid cells, lidar rays, obstacle packing, ``random`` ranges) and
    `swarmzoo.envs.scenario_registry` (YAML size, depth, no anchors or aliases).

    **Performance**: this env is the one-world view of the batched core
    (`swarmzoo.envs.swarm_core.SwarmCore`, pymunk physics with 4 substeps per step, every sensor
    batched over drones in numpy); ``uav_swarm_v2.vector_env(scenario, num_envs=B)`` steps ``B``
    worlds of the same core together, and its world ``b`` plays bit for bit the episode this env
    plays from the same seed. ``swarmzoo-bench [--vector]`` measures env- and agent-steps/s.

    **Example** (checked by the test suite as a doctest):

    >>> import numpy as np
    >>> from swarmzoo.envs import FLIGHT_STATES, uav_swarm_v2
    >>> env = uav_swarm_v2.parallel_env(scenario="find_target_9x10", comm_dim=2)
    >>> obs, infos = env.reset(seed=0)
    >>> env.agents, env.observation_space("uav_0").shape, env.action_space("uav_0").shape
    (['uav_0', 'uav_1', 'gcs'], (55,), (6,))
    >>> env.act_layout.slices
    {'move': slice(0, 4, None), 'comm': slice(4, 6, None)}
    >>> rng = np.random.default_rng(0)
    >>> for _ in range(5):  # 0.5 s of random commands; uav_0 says (0.5, -0.25)
    ...     actions = {a: rng.uniform(-1.0, 1.0, 6).astype(np.float32) for a in env.live_drones}
    ...     actions["uav_0"][4:] = (0.5, -0.25)
    ...     actions["gcs"] = np.zeros(2, dtype=np.float32)
    ...     obs, rewards, terminations, truncations, infos = env.step(actions)
    >>> all(env.observation_space(a).contains(o) for a, o in obs.items())
    True
    >>> env.obs_layout.get(obs["uav_0"], "elapsed")
    array([0.5], dtype=float32)
    >>> FLIGHT_STATES[int(env.obs_layout.get(obs["uav_0"], "flight_state").argmax())]
    'flying'
    >>> env.obs_layout.comm_slots_of(obs["uav_1"])[0]  # from uav_0: payload, sender, age, valid
    array([ 0.5 , -0.25,  0.  ,  0.1 ,  1.  ], dtype=float32)
    >>> sorted(infos["uav_0"]), infos["gcs"]
    (['collision', 'crashed', 'failed', 'landed', 'target_detected', 'took_off'], {})
    >>> env.close()

    **Version history**:

    * v2 — the env carries every message. The ground station ``gcs`` is a party (an agent
      with its own spaces; ``station="none"`` hides it); messages between parties travel in
      actions and observations through the env's channel (latency, jitter, loss, range,
      bandwidth, drawn from the env's stream), as ``comm_dim`` floats or byte ``packets``. In v1
      the channel lived inside each policy, so a policy chose its own loss. New scenario keys
      ``comms_jitter_s``, ``comms_range_m``, ``comms_slots``, ``comms_packet_bytes``,
      ``comm_dim``, ``packets``, ``station``; ``brief.comms`` is a `ChannelModel`.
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
        "name": "uav_swarm_v2",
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
        self.metadata = dict(self.metadata, render_fps=round(1.0 / cfg.physics.dt))
        self.n = n = cfg.n_agents
        self.spaces = sp = build_spaces(cfg)
        self.possible_agents = sp.agents
        self.drones = self.possible_agents[:n]
        self._index = {a: i for i, a in enumerate(self.possible_agents)}
        self.agents: list[str] = []
        self.obs_layout = sp.obs_layout
        self.station_layout = sp.station_layout
        self.act_layout = sp.act_layout
        self.state_layout = sp.state_layout
        self.state_space = sp.state_space()
        self._obs_space = sp.observation_space()
        self._act_space = sp.action_space()
        self._station = sp.station_layout is not None
        if self._station:
            self._st_obs_space = sp.observation_space(station=True)
            self._st_act_space = sp.action_space(station=True)
        self._parser = PartyActions(sp, self.possible_agents)
        self._core: SwarmCore | None = None
        self.brief: MissionBrief | None = None

    # ---- spaces -----------------------------------------------------------------------------

    def observation_space(self, agent: str) -> spaces.Box:
        return self._st_obs_space if agent == STATION and self._station else self._obs_space

    def action_space(self, agent: str) -> spaces.Box:
        return self._st_act_space if agent == STATION and self._station else self._act_space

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
            core = self._core = SwarmCore(self.config, 1, self.spaces)
        core.reset_world(0, None if seed is None else int(seed))
        self.brief = core.brief(0, tuple(self.drones))
        self.agents = list(self.possible_agents)
        obs = core.observe()[0]
        out = {a: obs[i] for i, a in enumerate(self.drones)}
        if self._station:
            out[STATION] = core.station_obs[0].copy()
        infos = party_infos(None, self.agents, self._index)
        if self.render_mode == "human":
            self.render()
        return out, infos

    @property
    def live_drones(self) -> list[str]:
        """The drones among `agents` (the parties that fly)."""
        return [a for a in self.agents if a != STATION]

    @property
    def world(self) -> WorldView:
        """The physical world of the current episode (read-only view; privileged)."""
        self._need_reset("world")
        return WorldView(self._core.world, 0)

    @property
    def _layout(self):
        return self._core.layouts[0]

    def channel_stats(self) -> ChannelStats:
        """What the channel carried this episode (privileged: metrics only)."""
        self._need_reset("channel_stats")
        return copy.deepcopy(self._core.channel.stats[0])

    # ---- copying --------------------------------------------------------------------------

    def __reduce__(self) -> tuple:
        """Pickle / ``copy.copy`` / ``copy.deepcopy`` support, before the first reset only.

        Before `reset` the env is its config: a copy is a fresh env built from the same
        `ScenarioConfig` and ``render_mode``. After `reset` it holds a pymunk space (C objects
        that cannot be copied or pickled faithfully), so copying raises TypeError: give worker
        processes a constructor instead (``functools.partial(uav_swarm_v2.parallel_env,
        scenario, **overrides)``) and reset each copy with its own seed; the same seed gives the
        same episode bit for bit.
        """
        if getattr(self, "brief", None) is not None or getattr(self, "_core", None) is not None:
            raise TypeError(
                f"{type(self).__name__} cannot be pickled or copied after reset(): it holds a "
                "pymunk space (C objects). Copy or pickle it before the first reset, or pass a "
                "constructor to workers instead, e.g. functools.partial(uav_swarm_v2."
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
        core = self._core
        cmd, comm, packets = self._parser.parse(actions, self.agents, core.live[0])
        r = core.step(cmd, comm, packets)
        live_names = [a for a in self.agents if a != STATION]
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
        if self._station:
            observations[STATION] = core.station_obs[0].copy()
            rewards[STATION] = float(r.team[0])
            truncations[STATION] = truncate and not success
            terminations[STATION] = ended and not truncations[STATION]
            live_names = [*live_names, STATION]
        events = None if r.events is None else r.events[0]
        infos = party_infos(events, live_names, self._index, self._metrics() if ended else None)
        if ended:
            self.agents = []
        elif np.count_nonzero(out):
            self.agents = [a for a in self.agents if a == STATION or not out[index[a]]]
        if self.render_mode == "human":
            self.render()
        return observations, rewards, terminations, truncations, infos

    # ---- helpers ----------------------------------------------------------------------------

    def _metrics(self) -> dict[str, Any]:
        return self._core.metrics(0)

    # ---- public extras ----------------------------------------------------------------------

    def _need_reset(self, what: str) -> None:
        if self.brief is None:
            raise RuntimeError(f"{what}() called before reset(); call reset() first")

    def episode_metrics(self) -> dict[str, Any]:
        """Team metrics so far plus ``path_length_per_agent`` (dict agent -> m)."""
        self._need_reset("episode_metrics")
        m = self._metrics()
        m["path_length_per_agent"] = dict(
            zip(self.drones, self._core.world.path_length[0].tolist())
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
        return self._core.snapshot(0, self.drones)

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
