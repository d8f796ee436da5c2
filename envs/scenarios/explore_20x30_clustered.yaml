# explore_20x30 with the 6 drones clustered in the bottom-left corner (1.2 m grid).
# Step limit raised to 9000 (900 s): a degenerate nearest-takeoff plan may give one drone
# nearly all 36 points (~200 m of flight + 36 x 4 s of scanning ~ 400 s).
id: explore_20x30_clustered
mission: explore
zone: [20.0, 30.0]
n_agents: 6
n_obstacles: 12
takeoff_layout: clustered
n_mission_points: 36
max_steps: 9000
