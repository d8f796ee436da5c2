"""Mission judgement and per-step rewards of `uav_swarm_v2`.

Success (terminates all agents), judged without knowing any planner's mission points:

* Find Target: the target has been detected by someone and every drone is landed within
  ``home_radius`` of its takeoff point;
* Explore: camera coverage of the free area >= ``coverage_goal`` and every drone is landed
  (anywhere).

"Every drone" excuses only drones taken out by an injected fault (the ``failure`` scenarios'
``faults``): a drone crashed by a collision is lost to the policy, and the mission cannot succeed
any more (v0 checked only the surviving drones, so crashing a drone counted as success). In 2D
mode (no landing) "landed" reads "parked": flying with horizontal speed <= ``land_speed``.
Success needs at least one drone that did not fail.

Rewards (weights: `swarmzoo.envs.config.RewardWeights`).

Every agent that acted this step receives (all functions work on ``(B, n)`` arrays of ``B``
worlds, `swarmzoo.envs.batch_world`)

    r_i = team + individual_i

Team term (shared, mission progress):
    ``coverage`` x (newly seen free cells / free cells)      -- both missions: seeing new ground
                                                               is progress for Explore and the
                                                               search itself for Find Target
  + ``detection``  on the step the target is first detected  -- Find Target only
  + ``success``    on the step the mission succeeds          -- both (success: see the env doc)

The ground station ``gcs`` (a party of the env, `swarmzoo.envs.channel`) receives the team term
alone: it flies nothing, so only the mission's progress is its to earn.

Individual terms:
    ``landed_home`` the first time agent i lands where the mission wants it once the goal is met
                    (Find Target: within ``home_radius`` of its takeoff point after the target
                    was found; Explore: anywhere after the coverage goal was reached; in 2D
                    mode "lands" reads "stops", speed below ``land_speed``)
  + ``collision``   x counted collision events of agent i this step (negative weight)
  + ``crash``       if agent i crashed this step (negative weight)
  + ``time``        every step (negative weight: finish sooner)

With the defaults a full Explore episode earns about coverage 10 + success 10 + landings, and
loses 0.01 per agent-step, so a 200 s mission costs 20 per agent: finishing fast matters.
"""

from __future__ import annotations

import numpy as np
from swarmzoo.envs.batch_world import CRASHED, FAILED, FLYING, LANDED, BatchWorld
from swarmzoo.envs.config import RewardWeights


def goal_met(
    mission: str, target_found: np.ndarray, coverage: np.ndarray, coverage_goal: float
) -> np.ndarray:
    """``(B,)``: Find Target: target found; Explore: coverage goal reached."""
    return target_found.copy() if mission == "find_target" else coverage >= coverage_goal


def parked(world: BatchWorld, mode_2d: bool) -> np.ndarray:
    """(B, n) bool: landed (2.5D) or flying with horizontal speed <= land_speed (2D)."""
    if not mode_2d:
        return world.state == LANDED
    v = world.vel
    return (world.state == FLYING) & (np.hypot(v[..., 0], v[..., 1]) <= world.cfg.land_speed)


def at_home(pos: np.ndarray, takeoff: np.ndarray, home_radius: float) -> np.ndarray:
    """(..., n) bool: within ``home_radius`` of the own takeoff point."""
    d = pos - takeoff
    return np.hypot(d[..., 0], d[..., 1]) <= home_radius


def success(
    world: BatchWorld, mission: str, mode_2d: bool, takeoff: np.ndarray, home_radius: float
) -> np.ndarray:
    """``(B,)``: no drone crashed, and every drone not failed by a fault parked (at home for
    Find Target). Call for the worlds whose goal is met (``takeoff``: ``(B, n, 2)``)."""
    if not mode_2d and not np.count_nonzero(world.n_landed):
        return np.zeros(len(world.n_landed), dtype=bool)  # nobody landed: no world succeeds
    state = world.state
    must = state != FAILED
    ok = parked(world, mode_2d)
    if mission == "find_target":
        ok &= at_home(world.pos, takeoff, home_radius)
    out = np.logical_and.reduce(ok | ~must, axis=1)
    out &= np.logical_or.reduce(must, axis=1)
    out &= ~np.logical_or.reduce(state == CRASHED, axis=1)
    if not mode_2d:
        out &= world.n_landed > 0
    return out


def team_reward(
    w: RewardWeights,
    new_coverage_frac: np.ndarray,
    first_detection: np.ndarray,
    success: np.ndarray,
) -> np.ndarray:
    """``(B,)`` team term of the step (also the ground station's reward)."""
    team = w.coverage * new_coverage_frac
    if np.count_nonzero(first_detection):
        team = np.where(first_detection, team + w.detection, team)
    if np.count_nonzero(success):
        team = np.where(success, team + w.success, team)
    return team


def step_rewards(
    w: RewardWeights,
    team: np.ndarray,
    collisions: np.ndarray | None,
    crashed: np.ndarray | None,
    landed_goal: np.ndarray | None,
    shape: tuple[int, int],
) -> np.ndarray:
    """``(B, n)`` rewards for all drones of every world (the env keeps the entries of the
    agents that acted); ``team`` is `team_reward`'s ``(B,)``. ``None`` event arrays mean no
    such event this step."""
    if collisions is None:  # w.collision * 0 + x == x bit for bit: one broadcast suffices
        r = np.repeat((team + w.time)[:, None], shape[1], axis=1)
    else:
        r = w.collision * collisions.astype(np.float64)
        r += (team + w.time)[:, None]
    if crashed is not None:
        r += w.crash * crashed
    if landed_goal is not None:
        r += w.landed_home * landed_goal
    return r
