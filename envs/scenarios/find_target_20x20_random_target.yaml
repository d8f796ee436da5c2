# find_target_20x20 with the target drawn at each reset anywhere free. Same K and step limit.
id: find_target_20x20_random_target
mission: find_target
zone: [20.0, 20.0]
n_agents: 4
n_obstacles: 11
takeoff_layout: edge
target: random
n_mission_points: 25
max_steps: 4000
