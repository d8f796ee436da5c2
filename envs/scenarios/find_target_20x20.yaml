# Table I, second row: Find Target, 20 x 20 m, 4 UAVs, 11 obstacles (r = 0.2 m),
# target at (3, 15, 1.3). Obstacle layout drawn from the reset seed.
# K = 25 mission points (16 m^2 per point, see find_target_9x10.yaml for the rule).
# max_steps = 4000 (400 s): the paper's nearest-takeoff assignment can give one drone half the
#   points; ~12 points, ~60 m of flight plus 12 x 4 s of scanning and the way home is ~150 s.
id: find_target_20x20
mission: find_target
zone: [20.0, 20.0]
n_agents: 4
n_obstacles: 11
obstacle_radius: 0.2
takeoff_layout: edge
target: [3.0, 15.0, 1.3]
n_mission_points: 25
cruise_altitude: 1.3
max_steps: 4000
home_radius: 0.5
