# explore_20x30 where one drone (drawn from the reset seed) fails at a time drawn uniformly in
# [40 s, 120 s]: mid-mission for the paper's plan. The failed drone is terminated; its mission
# points must be re-planned for the mission to succeed.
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
    window_s: [40.0, 120.0]
