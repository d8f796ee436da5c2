"""`Team`: one GMP, one AMP per agent and the channel between them.

The set-up every GMP-family policy drives (the scripted ``gmp_*`` / ``auction_*`` /
``lawnmower`` policies and ``learned_reassign``): the channel (latency and loss from
``brief.comms``) seeded from the policy seed, the GMP built on it, one shared `PathPlanner`
(clearance: drone radius plus the GMP's ``clearance_margin_m``) and one AMP per agent.

**Lost agents** (`Team.drop_lost`; the rule the failure scenarios turn on): an agent missing
from the observations is gone, and its AMP stops (no actions, no messages). An agent whose own
observation or info says it failed or crashed sends one last `AgentLost` report, then stops;
under the paper protocol it stops silently (the paper's AMP has no such message, and its GMP
would ignore it).

**Actions** (`Team.actions`): the AMPs' ``[vx, vy, vz, yaw_rate]`` commands, without ``vz`` in
the env's 2d mode; the team clock then advances one control step.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from swarmzoo.envs.brief import MissionBrief
from swarmzoo.planners.amp import STOPPED, AgentMissionPlanner, AmpParams
from swarmzoo.planners.comms import Channel
from swarmzoo.planners.gmp import GlobalMissionPlanner
from swarmzoo.planners.messages import GMP_ADDRESS, AgentLost
from swarmzoo.planners.paths import PathPlanner

#: Flight states that make an agent lost (it reports `AgentLost` once, then its AMP stops).
LOST_STATES = ("failed", "crashed")
#: The 2d mode's action ``[vx, vy, yaw_rate]`` out of the AMP's ``[vx, vy, vz, yaw_rate]``.
ACTION_2D = [0, 1, 3]


class Team:
    """The GMP, the AMPs and the channel of one episode (see the module docstring).

    Args:
        brief: the mission brief.
        seed: the policy seed (seeds the channel; the GMP gets it through ``make_gmp``).
        make_gmp: ``channel -> GlobalMissionPlanner`` (called once, after the channel exists).
        amp_params: knobs of the AMPs' task execution.
        move_controller_factory: ``brief -> MoveController`` per agent (None: the scripted one).
    """

    def __init__(
        self,
        brief: MissionBrief,
        seed: int,
        make_gmp: Callable[[Channel], GlobalMissionPlanner],
        amp_params: AmpParams | None = None,
        move_controller_factory: Callable[[MissionBrief], Any] | None = None,
    ) -> None:
        self.brief = brief
        self.flat = brief.mode == "2d"
        self.now = 0.0
        self._steps = 0
        chan_seed, _ = np.random.SeedSequence(int(seed)).spawn(2)
        self.channel = Channel(
            brief.comms.latency_s, brief.comms.loss_prob, np.random.default_rng(chan_seed)
        )
        self.gmp = make_gmp(self.channel)
        clearance = brief.drone_radius_m + self.gmp.params.clearance_margin_m
        planner = PathPlanner(brief.obstacles, brief.zone_size, clearance)  # shared map cache
        self.amps: dict[str, AgentMissionPlanner] = {}
        for a in brief.agents:
            mc = move_controller_factory(brief) if move_controller_factory else None
            self.amps[a] = AgentMissionPlanner(a, brief, self.channel, planner, mc, amp_params)

    def is_lost(self, agent: str, observations: dict, infos: dict) -> bool:
        """Whether ``agent``'s own observation or info says it failed or crashed."""
        ev = infos.get(agent) or {}
        return (
            self.brief.obs_layout.flight_state(observations[agent]) in LOST_STATES
            or bool(ev.get("failed"))
            or bool(ev.get("crashed"))
        )

    def drop_lost(self, observations: dict, infos: dict) -> None:
        """Stop the AMPs of agents that are gone or lost (lost ones report it first, except
        under the paper protocol)."""
        now = self.now
        for a, amp in self.amps.items():
            if amp.state == STOPPED:
                continue
            gone = a not in observations
            if not gone and self.is_lost(a, observations, infos):
                if self.gmp.protocol != "paper":  # the paper's AMP has no failure report
                    self.channel.send(AgentLost(a, GMP_ADDRESS, now, a), now)  # last report
                gone = True
            if gone:
                amp.stop(now)

    def actions(self, observations: dict) -> dict[str, np.ndarray]:
        """Every observed agent's AMP command (zeros for an unknown agent), then one step on."""
        out = {}
        for a, obs in observations.items():
            act = self.amps[a].step(obs, self.now) if a in self.amps else np.zeros(4, np.float32)
            out[a] = act[ACTION_2D] if self.flat else act
        self._steps += 1
        self.now = self._steps * self.brief.dt
        return out

    def events(self) -> list[tuple[float, str]]:
        """The GMP's and every AMP's event log, in time order."""
        events = list(self.gmp.events)
        for amp in self.amps.values():
            events += amp.events
        events.sort(key=lambda e: e[0])
        return events
