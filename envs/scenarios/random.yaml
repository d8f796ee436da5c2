# Procedural Find Target: at each reset the zone sides are drawn in [8, 30] m, the obstacle
# count at 1-3 per 100 m^2, their layout, and the target anywhere free, all from the reset seed.
# The number of drones stays fixed (n_agents, overridable) because PettingZoo fixes
# possible_agents for the env's lifetime. K suggested for the largest zone (16 m^2 per point
# of a 19 x 19 m mean zone); planners should rescale K from brief.zone_size.
# max_steps = 6000 covers a 30 x 30 m zone.
id: random
mission: find_target
zone: [30.0, 30.0]
n_agents: 4
takeoff_layout: edge
target: random
n_mission_points: 22
max_steps: 6000
random:
  zone_m: [8.0, 30.0]
  obstacles_per_100m2: [1.0, 3.0]
