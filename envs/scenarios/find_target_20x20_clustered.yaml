# find_target_20x20 with all 4 drones taking off from a tight 1.2 m grid in the bottom-left
# corner: nearest-takeoff assignment then degenerates, stressing the allocation. The target at
# (3, 15) is far from the cluster. Step limit raised to 6000 (one drone may fly most points).
id: find_target_20x20_clustered
mission: find_target
zone: [20.0, 20.0]
n_agents: 4
n_obstacles: 11
takeoff_layout: clustered
target: [3.0, 15.0, 1.3]
n_mission_points: 25
max_steps: 6000
