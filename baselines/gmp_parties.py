"""The GMP/AMP architecture as parties: the GMP at the ground station, an AMP on each drone.

As in the paper, the Global Mission Planner runs on the ground station and each drone runs its
own Agent Mission Planner and flight controller; they talk only through the env's channel
(`swarmzoo.planners.radio.Radio` over the env's byte packets), so the scenario's latency, loss
and bandwidth apply to every message, whatever the team believes about them.

**Lost agents.** A drone that fails or crashes leaves the episode and sends nothing more: its
AMP stops. Under the heartbeat protocol the GMP learns of it from the drone's silence
(``heartbeat_timeout_s``) and, where the policy re-plans, hands its points to the survivors;
the paper's GMP has no heartbeat and never learns of it.

**Clocks.** Each party reads the time from its own observation's ``elapsed`` field.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from swarmzoo.baselines.protocol import drone_action
from swarmzoo.envs.brief import MissionBrief
from swarmzoo.envs.channel import STATION
from swarmzoo.planners.amp import STOPPED, AgentMissionPlanner, AmpParams
from swarmzoo.planners.gmp import GlobalMissionPlanner
from swarmzoo.planners.paths import shared_planner
from swarmzoo.planners.radio import Radio

#: Flight states that take a drone out (its AMP stops).
LOST_STATES = ("failed", "crashed")
#: The 2d mode's action ``[vx, vy, yaw_rate]`` out of the AMP's ``[vx, vy, vz, yaw_rate]``.
ACTION_2D = [0, 1, 3]

MakeGmp = Callable[[MissionBrief, Radio, int], GlobalMissionPlanner]


def _channel_tail(brief: MissionBrief, radio: Radio) -> np.ndarray:
    """The ``comm`` (zeros: the planners talk in packets) and ``packets`` fields."""
    k = brief.comms.comm_dim
    out = radio.outbox()
    return out if not k else np.concatenate([np.zeros(k, dtype=np.float32), out])


def _check_obs(name: str, brief: MissionBrief, obs: np.ndarray, size: int) -> None:
    if np.shape(obs) != (size,):
        raise ValueError(f"{name}: observation has shape {np.shape(obs)}, expected ({size},)")


class GmpStation:
    """The ground station's policy: a GMP built by ``make_gmp`` on the station's radio."""

    def __init__(self, seed: int, make_gmp: MakeGmp, name: str = "gmp") -> None:
        self.seed, self.make_gmp, self.name = int(seed), make_gmp, name
        self.gmp: GlobalMissionPlanner | None = None

    def reset(self, brief: MissionBrief, observation: np.ndarray, info: dict[str, Any]) -> None:
        if not isinstance(brief, MissionBrief):
            raise TypeError(f"{self.name}.reset: brief must be a MissionBrief")
        if brief.n_agents < 1:
            raise ValueError(f"{self.name}.reset: brief.agents is empty; need at least one UAV")
        self.brief = brief
        self.radio = Radio(STATION, brief)
        self.layout = brief.station_layout
        self.gmp = self.make_gmp(brief, self.radio, self.seed)
        self.gmp.send_missions(float(self.layout.get(observation, "elapsed")[0]))

    def act(self, observation: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        if self.gmp is None:
            raise RuntimeError(f"{self.name}: act() before reset()")
        _check_obs(f"{self.name} at {STATION}", self.brief, observation, self.layout.size)
        now = float(self.layout.get(observation, "elapsed")[0])
        self.radio.ingest(self.layout.get(observation, "packets"))
        self.gmp.step(now)
        return _channel_tail(self.brief, self.radio)

    def debug_state(self) -> dict[str, Any]:
        """The plan and the GMP's event log, for plots and recordings."""
        g = self.gmp
        if g is None:
            return {}
        p = g.plan
        return {
            "samples": p.samples,
            "labels": p.labels,
            "mission_points": p.mission_points,
            "routes": p.routes,
            "current_routes": [
                np.asarray(g.assigned[a].point_ids(), dtype=np.intp) for a in self.brief.agents
            ],
            "events": list(g.events),
            "visited": sorted(g.visited),
            "lost": sorted(g.lost),
            "given_up": sorted(g.failed_points),
            "protocol": g.protocol,
            "plan_cpu_ms": 1000.0 * p.cpu_s,
            "replan_cpu_ms": 1000.0 * g.replan_cpu_s,
            "messages_sent": dict(self.radio.sent),
        }


class AmpDrone:
    """One drone's policy: its AMP and flight controller on the drone's radio.

    Args:
        agent: the drone (``uav_i``).
        params: the AMP's task-execution knobs (its ``protocol`` must match the GMP's).
        move_controller_factory: ``brief -> MoveController`` for MoveToPoint/ReturnHome (the
            hook for a learned controller); None: the scripted `PathFollower`.
        clearance_margin_m: path clearance beyond the hull radius (the GMP's parameter).
    """

    def __init__(
        self,
        agent: str,
        params: AmpParams,
        move_controller_factory: Callable[[MissionBrief], Any] | None = None,
        clearance_margin_m: float = 0.25,
    ) -> None:
        self.agent, self.params = agent, params
        self.move_controller_factory = move_controller_factory
        self.clearance_margin_m = float(clearance_margin_m)
        self.amp: AgentMissionPlanner | None = None

    def reset(self, brief: MissionBrief, observation: np.ndarray, info: dict[str, Any]) -> None:
        if self.agent not in brief.agents:
            raise ValueError(f"{self.agent}: not a drone of the brief {list(brief.agents)[:8]}")
        self.brief = brief
        self.flat = brief.mode == "2d"
        self.radio = Radio(self.agent, brief)
        clearance = brief.drone_radius_m + self.clearance_margin_m
        planner = shared_planner(brief.obstacles, brief.zone_size, clearance)
        mc = self.move_controller_factory(brief) if self.move_controller_factory else None
        self.amp = AgentMissionPlanner(self.agent, brief, self.radio, planner, mc, self.params)
        if self.amp.protocol == "paper":  # the start-up exchange: report available
            self.amp.report_available(observation, self._now(observation))

    def _now(self, obs: np.ndarray) -> float:
        return float(self.brief.obs_layout.get(obs, "elapsed")[0])

    def act(self, observation: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        if self.amp is None:
            raise RuntimeError(f"{self.agent}: act() before reset()")
        lay = self.brief.obs_layout
        _check_obs(self.agent, self.brief, observation, lay.size)
        now = self._now(observation)
        self.radio.ingest(lay.get(observation, "packets"))
        if self.amp.state != STOPPED and (
            lay.flight_state(observation) in LOST_STATES
            or (info or {}).get("failed")
            or (info or {}).get("crashed")
        ):
            self.amp.stop(now)
        move = self.amp.step(observation, now)
        move = move[ACTION_2D] if self.flat else move
        return drone_action(self.brief, move, _channel_tail(self.brief, self.radio))

    def debug_state(self) -> dict[str, Any]:
        if self.amp is None:
            return {}
        return {
            "amp_state": self.amp.state,
            "events": list(self.amp.events),
            "messages_sent": dict(self.radio.sent),
        }
