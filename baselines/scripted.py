"""Scripted policies: the random floor and the GMP/AMP family.

Every GMP-family policy is the same machinery: one `GlobalMissionPlanner`, one
`AgentMissionPlanner` per agent and a `Channel` between them (latency and loss from
``brief.comms``, seeded from the policy seed). They differ only in the route strategy, in
lost-agent re-planning, and (``lawnmower``) in where the waypoints come from:

=================  ================================  ===================  ==========
name               strategy                          lost-agent re-plan   protocol
=================  ================================  ===================  ==========
gmp_paper          PaperStrategy (Eq. 4 + NN chain)  no (the paper)       paper
gmp_paper_replan   PaperStrategy                     yes                  heartbeat
gmp_2opt           TwoOptStrategy                    no                   heartbeat
gmp_balanced       BalancedStrategy                  no                   heartbeat
gmp_minmax         MinMaxStrategy                    no                   heartbeat
auction_minmax     AuctionMinMaxStrategy             yes (re-auction)     heartbeat
auction_minmax_    AuctionMinMaxStrategy, scans      yes (re-auction)     heartbeat
  flyby            only where the camera has not
                   seen (``scan_selection``)
lawnmower          boustrophedon strips, no scans    no                   heartbeat
=================  ================================  ===================  ==========

The protocol (``GmpParams.protocol`` = ``AmpParams.protocol``, see ``swarmzoo.planners.amp``):
``paper`` is the paper's message discipline (availability exchange before the plan is sent,
mission acknowledgements, reports only when a task ends or the event fires, no heartbeat);
``heartbeat`` adds the periodic heartbeat that lost-agent detection needs.

The GMP, the AMPs and the channel are a `swarmzoo.planners.team.Team`, which also holds the
lost-agent rule (an agent missing from the observations, failed or crashed stops its AMP).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import numpy as np
from swarmzoo.baselines.protocol import action_dim
from swarmzoo.envs.brief import MissionBrief
from swarmzoo.planners import strategies
from swarmzoo.planners.amp import AgentMissionPlanner, AmpParams
from swarmzoo.planners.comms import Channel
from swarmzoo.planners.gmp import GlobalMissionPlanner, GmpParams
from swarmzoo.planners.lawnmower import lawnmower_plan
from swarmzoo.planners.team import Team


class RandomPolicy:
    """Uniform random actions in [-1, 1] from the policy's own seeded generator (the floor)."""

    name = "random"

    def __init__(self, seed: int = 0) -> None:
        self.seed = int(seed)
        self._rng = np.random.default_rng(self.seed)
        self._dim: int | None = None

    def reset(self, brief: MissionBrief, observations: dict, infos: dict) -> None:
        self._rng = np.random.default_rng(self.seed)
        self._dim = action_dim(brief)

    def act(self, observations: dict, infos: dict) -> dict[str, np.ndarray]:
        if self._dim is None:
            raise RuntimeError("random: act() before reset()")
        return {a: self._rng.uniform(-1.0, 1.0, self._dim).astype(np.float32) for a in observations}


class GmpPolicy:
    """The GMP/AMP architecture as a policy.

    Args:
        seed: seeds the GMP's sampling/k-means and the channel.
        strategy: a `RouteStrategy` instance (default `PaperStrategy`).
        replan_lost_agents: beyond the paper: re-assign a lost agent's points.
        gmp_params, amp_params: knobs of the planner and of task execution.
        move_controller_factory: ``brief -> MoveController`` for MoveToPoint/ReturnHome (the
            hook for a learned controller); default: the scripted `PathFollower`.
        sweep_spacing: lawnmower lanes instead of k-means mission points (None = k-means).
        name: the registry name (for logs).
    """

    def __init__(
        self,
        seed: int = 0,
        strategy=None,
        replan_lost_agents: bool = False,
        gmp_params: GmpParams | None = None,
        amp_params: AmpParams | None = None,
        move_controller_factory: Callable[[MissionBrief], Any] | None = None,
        sweep_spacing: float | None = None,
        name: str = "gmp",
    ) -> None:
        self.seed = int(seed)
        self.strategy = strategy if strategy is not None else strategies.PaperStrategy()
        self.replan_lost_agents = bool(replan_lost_agents)
        self.gmp_params = gmp_params or GmpParams()
        self.amp_params = amp_params or AmpParams()
        gp, ap = self.gmp_params.protocol, self.amp_params.protocol
        if gp is not None and ap is not None and gp != ap:
            raise ValueError(
                f"{name}: gmp_params.protocol={gp!r} and amp_params.protocol={ap!r} "
                f"must agree (the GMP and the AMPs speak one protocol)"
            )
        proto = gp or ap or "heartbeat"
        self.gmp_params = dataclasses.replace(self.gmp_params, protocol=proto)
        self.amp_params = dataclasses.replace(self.amp_params, protocol=proto)
        self.move_controller_factory = move_controller_factory
        self.sweep_spacing = sweep_spacing
        if sweep_spacing is not None and self.gmp_params.scan_selection == "coverage":
            raise ValueError(
                f"{name}: lawnmower sweeps (sweep_spacing) never scan, so "
                f"gmp_params.scan_selection='coverage' cannot apply"
            )
        self.name = name
        self.team: Team | None = None

    @property
    def gmp(self) -> GlobalMissionPlanner | None:
        return self.team.gmp if self.team is not None else None

    @property
    def amps(self) -> dict[str, AgentMissionPlanner]:
        return self.team.amps if self.team is not None else {}

    @property
    def channel(self) -> Channel | None:
        return self.team.channel if self.team is not None else None

    @property
    def now(self) -> float:
        return self.team.now if self.team is not None else 0.0

    def reset(self, brief: MissionBrief, observations: dict, infos: dict) -> None:
        if not isinstance(brief, MissionBrief):
            raise TypeError(
                f"{self.name}.reset: brief must be a MissionBrief, got {type(brief).__name__}"
            )
        if brief.n_agents < 1:
            raise ValueError(f"{self.name}.reset: brief.agents is empty; need at least one UAV")
        self.brief = brief
        plan = None
        if self.sweep_spacing is not None:
            plan = lawnmower_plan(brief, self.gmp_params, self.sweep_spacing)

        def make_gmp(channel: Channel) -> GlobalMissionPlanner:
            return GlobalMissionPlanner(
                brief,
                channel,
                self.strategy,
                self.seed,
                self.gmp_params,
                self.replan_lost_agents,
                plan=plan,
            )

        self.team = Team(brief, self.seed, make_gmp, self.amp_params, self.move_controller_factory)
        if self.gmp.protocol == "paper":  # the start-up exchange: every AMP reports available
            for a, amp in self.amps.items():
                if a in observations:
                    amp.report_available(observations[a], self.now)
        self.gmp.send_missions(self.now)

    def act(self, observations: dict, infos: dict) -> dict[str, np.ndarray]:
        if self.gmp is None:
            raise RuntimeError(f"{self.name}: act() before reset()")
        layout = self.brief.obs_layout
        for a, obs in observations.items():
            if a not in self.amps:
                raise ValueError(
                    f"{self.name}.act: observation for unknown agent {a!r}; "
                    f"the brief's agents are {list(self.amps)}"
                )
            if np.shape(obs) != (layout.size,):
                raise ValueError(
                    f"{self.name}.act: observations[{a!r}] has shape "
                    f"{np.shape(obs)}, expected ({layout.size},)"
                )
        self.team.drop_lost(observations, infos)
        self.gmp.step(self.now)
        return self.team.actions(observations)

    def debug_state(self) -> dict[str, Any]:
        """Plan and event log for plots and recordings."""
        if self.gmp is None:
            return {}
        p = self.gmp.plan
        events = self.team.events()
        current = [
            np.asarray(self.gmp.assigned[a].point_ids(), dtype=np.intp) for a in self.brief.agents
        ]
        return {
            "samples": p.samples,
            "labels": p.labels,
            "mission_points": p.mission_points,
            "routes": p.routes,
            "current_routes": current,
            "events": events,
            "visited": sorted(self.gmp.visited),
            "lost": sorted(self.gmp.lost),
            "given_up": sorted(self.gmp.failed_points),
            "protocol": self.gmp.protocol,
            "plan_cpu_ms": 1000.0 * p.cpu_s,
            "replan_cpu_ms": 1000.0 * self.gmp.replan_cpu_s,
            "amp_states": {a: amp.state for a, amp in self.amps.items()},
        }


#: Keyword arguments a GMP-family factory accepts besides ``seed`` (what it is made of, its
#: strategy, re-planning and name, is fixed by the registry name).
GMP_POLICY_KWARGS = ("gmp_params", "amp_params", "move_controller_factory")


def _check_kwargs(name: str, kwargs: dict[str, Any], allowed: tuple[str, ...]) -> None:
    unknown = sorted(set(kwargs) - set(allowed))
    if unknown:
        raise TypeError(
            f"{name}: unknown keyword arguments {unknown}; allowed: {['seed', *allowed]}"
        )


def _fill(name: str, params: Any, field: str, value: str) -> Any:
    """``params`` with ``field`` set to the policy's ``value`` where it is None; a different
    explicit choice is an error, not silently replaced."""
    have = getattr(params, field)
    if have is None:
        return dataclasses.replace(params, **{field: value})
    if have != value:
        kind = "gmp_params" if isinstance(params, GmpParams) else "amp_params"
        raise ValueError(
            f"{name}: {kind}.{field}={have!r} contradicts the policy, which uses {value!r}"
        )
    return params


def _gmp(
    name: str,
    strategy_cls=None,
    replan: bool = False,
    scan_selection: str = "all",
    protocol: str = "heartbeat",
    **fixed,
) -> Callable[..., GmpPolicy]:
    def factory(seed: int = 0, **kwargs: Any) -> GmpPolicy:
        _check_kwargs(name, kwargs, GMP_POLICY_KWARGS)
        kw = dict(replan_lost_agents=replan, name=name, **fixed)
        if strategy_cls is not None:
            kw["strategy"] = strategy_cls()
        kw.update(kwargs)
        # The scan selection is part of what the name means: user params left at None get it,
        # and a different explicit choice is an error, not silently replaced.
        params = _fill(name, kw.get("gmp_params") or GmpParams(), "scan_selection", scan_selection)
        kw["gmp_params"] = _fill(name, params, "protocol", protocol)
        kw["amp_params"] = _fill(name, kw.get("amp_params") or AmpParams(), "protocol", protocol)
        return GmpPolicy(seed=seed, **kw)

    factory.__name__ = f"make_{name}"
    return factory


def _make_random(seed: int = 0, **kwargs: Any) -> RandomPolicy:
    _check_kwargs("random", kwargs, ())
    return RandomPolicy(seed=seed)


#: Lawnmower lanes: the forward camera sees ~2 m to each side at full range (3.05 m x sin 42°).
LAWNMOWER_SPACING_M = 3.5

SCRIPTED_POLICIES: dict[str, Callable[..., Any]] = {
    "random": _make_random,
    "gmp_paper": _gmp("gmp_paper", strategies.PaperStrategy, protocol="paper"),
    "gmp_paper_replan": _gmp("gmp_paper_replan", strategies.PaperStrategy, replan=True),
    "gmp_2opt": _gmp("gmp_2opt", strategies.TwoOptStrategy),
    "gmp_balanced": _gmp("gmp_balanced", strategies.BalancedStrategy),
    "gmp_minmax": _gmp("gmp_minmax", strategies.MinMaxStrategy),
    "auction_minmax": _gmp("auction_minmax", strategies.AuctionMinMaxStrategy, replan=True),
    "auction_minmax_flyby": _gmp(
        "auction_minmax_flyby",
        strategies.AuctionMinMaxStrategy,
        replan=True,
        scan_selection="coverage",
    ),
    "lawnmower": _gmp("lawnmower", sweep_spacing=LAWNMOWER_SPACING_M),
}
