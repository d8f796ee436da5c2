# Table I, first row (Sampedro et al. 2016, sec. IV): Find Target, 9 x 10 m, 2 UAVs,
# 6 cylindrical obstacles (r = 0.2 m), target ArUco marker at (2, 7, 1.3).
# Obstacle positions are not given by the paper: drawn from the reset seed (layout.py rules).
# K = 6 mission points: ~15 m^2 of zone per point, so a 360 deg scan with the ~3 m camera range
#   at each k-means centroid covers its Voronoi cell (radius ~2.2 m) with room for occlusion.
# max_steps = 3000 (300 s at dt 0.1): a single drone flying all 6 points (~25 m at 1 m/s),
#   scanning 4 s at each, returning home and landing needs ~60 s; 5x headroom.
id: find_target_9x10
mission: find_target
zone: [9.0, 10.0]
n_agents: 2
n_obstacles: 6
obstacle_radius: 0.2
takeoff_layout: edge
target: [2.0, 7.0, 1.3]
n_mission_points: 6
cruise_altitude: 1.3
max_steps: 3000
home_radius: 0.5
