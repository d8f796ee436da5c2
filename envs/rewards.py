"""Per-step rewards of `uav_swarm_v0` (weights: `swarmzoo.envs.config.RewardWeights`).

Every agent that acted this step receives

    r_i = team + individual_i

Team term (shared, mission progress):
    ``coverage`` x (newly seen free cells / free cells)      -- both missions: seeing new ground
                                                               is progress for Explore and the
                                                               search itself for Find Target
  + ``detection``  on the step the target is first detected  -- Find Target only
  + ``success``    on the step the mission succeeds          -- both (success: see the env doc)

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

from swarmzoo.envs.config import RewardWeights


def step_rewards(w: RewardWeights, new_coverage_frac: float, first_detection: bool,
                 success: bool, collisions: np.ndarray, crashed: np.ndarray,
                 landed_goal: np.ndarray) -> np.ndarray:
    """(N,) rewards for all drones (the env keeps the entries of the agents that acted)."""
    team = w.coverage * new_coverage_frac
    if first_detection:
        team += w.detection
    if success:
        team += w.success
    r = w.collision * collisions.astype(np.float64)
    r += team + w.time
    if np.count_nonzero(crashed):
        r += w.crash * crashed
    if np.count_nonzero(landed_goal):
        r += w.landed_home * landed_goal
    return r
