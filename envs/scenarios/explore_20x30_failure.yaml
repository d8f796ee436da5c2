# explore_20x30 where one drone (drawn from the reset seed) fails at a time drawn uniformly in
# [15 s, 40 s]: mid-mission for every planner (the paper's plan
# takes ~70-90 s here, the fastest scripted sweeps ~35 s). The failed drone is terminated; its mission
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
    window_s: [15.0, 40.0]
