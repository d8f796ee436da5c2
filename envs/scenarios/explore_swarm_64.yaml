# Scale preset: 64 drones exploring an 80 x 80 m zone. Density as in explore_20x30:
# 100 m^2 of zone per drone and 2 obstacles per 100 m^2 (128 obstacles); K = 400 (16 m^2 each).
# Takeoff: one row along the bottom side, 1.25 m apart.
# max_steps = 8000 (800 s): with nearest-takeoff assignment each drone gets a 1.25 m wide
#   column of the zone (~6 points), i.e. ~160 m of flight up and back plus scans (~200 s).
id: explore_swarm_64
mission: explore
zone: [80.0, 80.0]
n_agents: 64
n_obstacles: 128
takeoff_layout: edge
n_mission_points: 400
max_steps: 8000
