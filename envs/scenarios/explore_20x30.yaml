# Table I, third row: Explore, 20 x 30 m, 6 UAVs, 12 obstacles (r = 0.2 m), no target.
# Success: camera coverage of the free area >= 95 % and every surviving drone landed.
# K = 36 mission points (~16.7 m^2 per point: a 360 deg scan with the ~3 m camera range at each
#   k-means centroid covers its Voronoi cell).
# max_steps = 6000 (600 s): a slow plan with one drone doing ~15 points (~90 m of flight at
#   1 m/s, 15 x 4 s of scanning, take-off and landing) needs ~200 s; 3x headroom.
id: explore_20x30
mission: explore
zone: [20.0, 30.0]
n_agents: 6
n_obstacles: 12
obstacle_radius: 0.2
takeoff_layout: edge
target: null
n_mission_points: 36
cruise_altitude: 1.3
max_steps: 6000
coverage_goal: 0.95
