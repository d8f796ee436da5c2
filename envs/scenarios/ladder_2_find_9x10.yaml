# Ladder rung 2: two drones find a target drawn at each reset in an open 9 x 10 m zone (Table I's
# Find Target zone without its obstacles) and land. K = 6 mission points, as in Table I.
id: ladder_2_find_9x10
mission: find_target
zone: [9.0, 10.0]
n_agents: 2
n_obstacles: 0
takeoff_layout: edge
target: random
n_mission_points: 6
max_steps: 3000
