# explore_20x30 where one drone (drawn from the reset seed) fails at a time drawn uniformly in
# [5 s, 15 s]: early in the mission for every planner (the paper's plan takes ~70-90 s here, the
# fastest scripted sweeps ~35 s), so most of its region is still unseen. The failed drone is
# terminated; its mission points must be re-planned for the mission to succeed. (A later failure
# often leaves so little unseen that the teammates' cameras cover it by chance.)
id: explore_20x30_failure
mission: explore
zone: [20.0, 30.0]
n_agents: 6
n_obstacles: 12
takeoff_layout: edge
n_mission_points: 36
max_steps: 6000
faults:
  - agent: null
    window_s: [5.0, 15.0]
