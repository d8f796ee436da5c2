"""Scripted teams: the random floor and the GMP/AMP family.

Every GMP-family team is the same machinery: a `GlobalMissionPlanner` at the ground station and
an `AgentMissionPlanner` with its flight controller on each drone
(`swarmzoo.baselines.gmp_parties`), talking over the env's channel in byte packets (the team
asks the env for ``packets=True``). They differ only in the route strategy, in lost-agent
re-planning, and (``lawnmower``) in where the waypoints come from:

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
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import numpy as np
from swarmzoo.baselines.gmp_parties import AmpDrone, GmpStation
from swarmzoo.baselines.protocol import Team, action_dim, drone_action
from swarmzoo.envs.brief import MissionBrief
from swarmzoo.planners import strategies
from swarmzoo.planners.amp import AmpParams
from swarmzoo.planners.gmp import GlobalMissionPlanner, GmpParams
from swarmzoo.planners.lawnmower import lawnmower_plan


class RandomDrone:
    """Uniform random moves in [-1, 1] from the drone's own seeded generator (the floor)."""

    def __init__(self, agent: str, seed: int = 0) -> None:
        self.agent, self.seed = agent, int(seed)
        self._dim: int | None = None

    def reset(self, brief: MissionBrief, observation: np.ndarray, info: dict) -> None:
        self._rng = np.random.default_rng(self.seed)
        self.brief = brief
        self._dim = action_dim(brief)

    def act(self, observation: np.ndarray, info: dict) -> np.ndarray:
        if self._dim is None:
            raise RuntimeError("random: act() before reset()")
        move = self._rng.uniform(-1.0, 1.0, self._dim).astype(np.float32)
        return drone_action(self.brief, move)


def gmp_team(
    name: str,
    strategy_factory: Callable[[], Any] | None = None,
    replan_lost_agents: bool = False,
    gmp_params: GmpParams | None = None,
    amp_params: AmpParams | None = None,
    move_controller_factory: Callable[[MissionBrief], Any] | None = None,
    sweep_spacing: float | None = None,
) -> Team:
    """The `Team` of a GMP-family policy (see the module docstring).

    Args:
        strategy_factory: makes the `RouteStrategy` (default `PaperStrategy`).
        replan_lost_agents: beyond the paper: re-assign a lost agent's points.
        gmp_params, amp_params: knobs of the planner and of task execution (one protocol).
        move_controller_factory: ``brief -> MoveController`` for MoveToPoint/ReturnHome on each
            drone (the hook for a learned controller); default: the scripted `PathFollower`.
        sweep_spacing: lawnmower lanes instead of k-means mission points (None = k-means).
    """
    gp = gmp_params or GmpParams()
    ap = amp_params or AmpParams()
    if gp.protocol is not None and ap.protocol is not None and gp.protocol != ap.protocol:
        raise ValueError(
            f"{name}: gmp_params.protocol={gp.protocol!r} and amp_params.protocol="
            f"{ap.protocol!r} must agree (the GMP and the AMPs speak one protocol)"
        )
    proto = gp.protocol or ap.protocol or "heartbeat"
    gp = dataclasses.replace(gp, protocol=proto)
    ap = dataclasses.replace(ap, protocol=proto)
    if sweep_spacing is not None and gp.scan_selection == "coverage":
        raise ValueError(
            f"{name}: lawnmower sweeps (sweep_spacing) never scan, so "
            f"gmp_params.scan_selection='coverage' cannot apply"
        )
    make_strategy = strategy_factory or strategies.PaperStrategy

    def make_gmp(brief: MissionBrief, radio: Any, seed: int) -> GlobalMissionPlanner:
        plan = None if sweep_spacing is None else lawnmower_plan(brief, gp, sweep_spacing)
        return GlobalMissionPlanner(
            brief, radio, make_strategy(), seed, gp, replan_lost_agents, plan=plan
        )

    def station(seed: int) -> GmpStation:
        return GmpStation(seed, make_gmp, name)

    def drone(agent: str, seed: int) -> AmpDrone:
        return AmpDrone(agent, ap, move_controller_factory, gp.clearance_margin_m)

    return Team(name, drone, station, {"packets": True})


#: Keyword arguments a GMP-family factory accepts (what it is made of, its strategy, re-planning
#: and name, is fixed by the registry name).
GMP_POLICY_KWARGS = ("gmp_params", "amp_params", "move_controller_factory")


def _check_kwargs(name: str, kwargs: dict[str, Any], allowed: tuple[str, ...]) -> None:
    unknown = sorted(set(kwargs) - set(allowed))
    if unknown:
        raise TypeError(f"{name}: unknown keyword arguments {unknown}; allowed: {list(allowed)}")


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
) -> Callable[..., Team]:
    def factory(**kwargs: Any) -> Team:
        _check_kwargs(name, kwargs, GMP_POLICY_KWARGS)
        kw = dict(fixed, **kwargs)
        # The scan selection is part of what the name means: user params left at None get it,
        # and a different explicit choice is an error, not silently replaced.
        params = _fill(name, kw.get("gmp_params") or GmpParams(), "scan_selection", scan_selection)
        kw["gmp_params"] = _fill(name, params, "protocol", protocol)
        kw["amp_params"] = _fill(name, kw.get("amp_params") or AmpParams(), "protocol", protocol)
        return gmp_team(name, strategy_cls, replan, **kw)

    factory.__name__ = f"make_{name}"
    return factory


def _make_random(**kwargs: Any) -> Team:
    _check_kwargs("random", kwargs, ())
    return Team("random", RandomDrone)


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
