# Scale preset: 256 drones exploring a 160 x 160 m zone (100 m^2 per drone, 2 obstacles per
# 100 m^2 = 512 obstacles, as explore_20x30); K = 1600 (16 m^2 each). Takeoff: two rows of 128
# along the bottom side. max_steps = 12000 (1200 s): a front-row drone's column is 160 m long
# (~320 m of flight up and back plus ~12 scans).
id: explore_swarm_256
mission: explore
zone: [160.0, 160.0]
n_agents: 256
n_obstacles: 512
takeoff_layout: edge
n_mission_points: 1600
max_steps: 12000
