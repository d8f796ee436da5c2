# find_target_9x10 with the target drawn at each reset anywhere free (>= 1 m from the walls,
# >= 2 m from the takeoff points, obstacles kept >= 1.2 m from it). Same K and step limit.
id: find_target_9x10_random_target
mission: find_target
zone: [9.0, 10.0]
n_agents: 2
n_obstacles: 6
takeoff_layout: edge
target: random
n_mission_points: 6
max_steps: 3000
