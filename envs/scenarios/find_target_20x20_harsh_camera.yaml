# find_target_20x20 (Table I, second row) under a harsher sensor: the AR.Drone 2.0's usual
# 640 x 360 video stream instead of the 1280 x 720 sensor, and a marker that is read only within
# 60 deg of its normal (see swarmzoo.envs.brief.CameraModel for both derivations).
# * 640 px halves the focal length in pixels (355 px), so the 0.15 m marker's 35 px detection
#   range halves too: 3.05 m -> 1.52 m (target detection and the coverage map alike).
# * The marker stands upright at (3, 15, 1.3) facing +x (0 deg: into the zone, away from the
#   nearest wall, x = 0 at 3 m): a drone must see it from the +x side, within 60 deg.
# n_mission_points is left to the rule (free area / 2 r^2 with r = range - 0.25 m: K = 123),
#   since the brief's camera tells every planner the shorter range; max_steps = 9000 (900 s):
#   the paper's nearest-takeoff assignment can give one drone ~60 of the 123 points.
id: find_target_20x20_harsh_camera
mission: find_target
zone: [20.0, 20.0]
n_agents: 4
n_obstacles: 11
obstacle_radius: 0.2
takeoff_layout: edge
target: [3.0, 15.0, 1.3]
cruise_altitude: 1.3
max_steps: 9000
home_radius: 0.5
camera:
  width_px: 640
  height_px: 360
  marker_facing_deg: 0.0
  max_view_angle_deg: 60.0
