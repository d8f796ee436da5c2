# Ladder rung 1 (easiest): one drone, an open 6 x 6 m zone, a target drawn at each reset. It takes
# off, finds the marker with its camera and lands back home. K = 2 mission points.
id: ladder_1_find_6x6
mission: find_target
zone: [6.0, 6.0]
n_agents: 1
n_obstacles: 0
takeoff_layout: edge
target: random
n_mission_points: 2
max_steps: 1500
