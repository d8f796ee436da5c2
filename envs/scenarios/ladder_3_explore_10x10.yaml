# Ladder rung 3: three drones explore a 10 x 10 m zone with three obstacles (r = 0.2 m) and land:
# camera coverage of the free area >= 95 %. K = 6 mission points (~16.7 m^2 each, as in Table I).
id: ladder_3_explore_10x10
mission: explore
zone: [10.0, 10.0]
n_agents: 3
n_obstacles: 3
obstacle_radius: 0.2
takeoff_layout: edge
target: null
n_mission_points: 6
cruise_altitude: 1.3
max_steps: 3000
coverage_goal: 0.95
