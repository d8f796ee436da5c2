"""Allowed values and explicit budgets of the scenario and platform configs.

Every budget bounds what one config can make the env build or run (grid cells, rays, obstacles,
steps, faults), so an impossible or hostile value is a `ValueError` naming the field at
construction, never a minutes-long flood fill or an out-of-memory error later.
`swarmzoo.envs.config.ScenarioConfig` and `swarmzoo.envs.platform_config.EnvConfig` check them.
"""

from __future__ import annotations

COLLISION_MODES = ("crash", "penalty")
TAKEOFF_LAYOUTS = ("edge", "clustered")
MIN_ZONE_M = 3.0

#: Most cells of any grid the env builds: the 0.1 m reachability grid of the layout
#: (`swarmzoo.envs.layout.GRID_RES_M`) and the padded coverage grid. 16 M cells keep each grid
#: under ~100 MB and a flood fill well under a second; it caps the zone area at 160,000 m^2.
MAX_GRID_CELLS = 16_000_000
MAX_ZONE_M = 4000.0
#: Coverage stencil budget: ceil(camera detection range / coverage_cell) <= this (32: ~300 MB
#: and ~0.5 s to build the stencils once; the default 3.05 m / 0.25 m is 13).
MAX_STENCIL_RATIO = 32
MAX_COVERAGE_CELL_M = 5.0
MAX_LIDAR_RAYS = 1024
#: Ray budget: n_agents * lidar_rays.
MAX_TOTAL_RAYS = 65536
MAX_LIDAR_RANGE_M = 200.0
MAX_AGENTS = 4096
MAX_TEAMMATES = 64
MAX_OBSTACLES = 4096
MAX_MISSION_POINTS = 100_000
MAX_STEPS = 10**9
MAX_FAULTS = 1024
MAX_TIME_S = 1e9
MIN_DT = 1e-4
MAX_REWARD = 1e6
#: Obstacle packing limit: obstacles drawn by the layout generator, as discs of the minimum
#: centre spacing s, may fill at most this fraction of the area their centres can reach
#: (``(W - 2 wall + s) x (H - 2 wall + s)``, see `swarmzoo.envs.layout.obstacle_spacing`).
#: Random sequential packing jams near 0.55; below 0.35 the rejection sampler succeeds within its
#: budget. Table I's densest scenario (find_target_9x10) is at 0.18.
MAX_PACKING = 0.35
