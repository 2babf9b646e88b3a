# Robot profile: Unitree Go1 driven through unitree_ros_to_real (unitree_legged_real's twist_sub
# node) and move_base. Read by `robot-adapter --robot go1` (built into the binary; `--profile
# FILE` loads an edited copy) and by the mock robot. Units: metres, seconds, radians.
#
# Sources:
# - topics: unitreerobotics/unitree_ros_to_real v3.8.0 (Go1, unitree_legged_sdk 3.8):
#   twist_sub subscribes `cmd_vel` (geometry_msgs/Twist) -> HighCmd mode 2, and keeps sending
#   the last command it got: the adapter sends a zero twist when it stops the robot. The official package
#   publishes no nav_msgs/Odometry; `odom` comes from a community republisher (e.g.
#   aatb-ch/go1_republisher) or from the motion capture itself.
# - frames: unitree_ros robots/go1_description (link `base`, fixed joint to `trunk`).
# - size: go1_description xacro/const.xacro (trunk 0.3762 m long, hips at x = +-0.1881 m,
#   y = +-0.04675 m, thigh offset 0.08 m) gives a standing envelope of about 0.65 m x 0.28 m,
#   so the circumscribed radius is sqrt(0.325^2 + 0.14^2) = 0.36 m.
# - speed limits: conservative indoor navigation values, far below the robot's limit.
# - move_base action interface, and its own /move_base_simple/goal subscription that our goal
#   topic must avoid: ros-planning/navigation, move_base.cpp.
robot: go1
robot_id: go1
frames:
  map: map
  odom: odom
  base: base
topics:
  goal: /vit_astar/goal
  move_base: /move_base
  plan: /vit_astar/global_plan
  map: /map
  costmap: /move_base/global_costmap/costmap
  pose_out: /vit_astar/robot_pose
  make_plan: /vit_astar/make_plan
  cancel: /vit_astar/cancel
  cmd_vel: /cmd_vel
localisation:
  # Drivers, units, axes and mount offset: see spot.yaml. Default: PhaseSpace's example node.
  driver: phasespace-sdk
  rigid_id: 2
  offset: { x: 0.0, y: 0.0, z: 0.0, yaw: 0.0 }
  mount: { x: 0.0, y: 0.0, z: 0.0, roll: 0.0, pitch: 0.0, yaw: 0.0 }
  stale_after_s: 0.5
  max_clock_skew_s: 0.1
  map_odom_tf: true
map:
  map_id: go1-map
  threshold: 65.0
  unknown: occupied
  inflation_margin_m: 0.10
  # Cost model, decay rate (per metre) and map source: see spot.yaml. Inscribed radius 0.14 m
  # (half the width), inflation radius 0.46 m (footprint radius + margin).
  cost_model: costmap
  cost_scaling_factor: 10.0
  source: map
  # Shortest time between two uploads of the ROS map, seconds: maps arriving sooner (a global
  # costmap's updates) are merged and the latest goes up when it is over. Each upload is a new
  # revision and re-plans a running goal (counted against execution.max_replans).
  min_upload_interval_s: 2.0
footprint_radius_m: 0.36
# Footprint width, metres (the 0.28 m wide standing envelope above).
footprint_width_m: 0.28
speed:
  max_vel_x: 0.5
  max_vel_y: 0.3
  max_vel_theta: 1.0
execution:
  waypoint_spacing_m: 0.75
  planner: vit
  goal_tolerance_m: 0.2
  blocked_progress_m: 0.15
  blocked_after_s: 10.0
  max_replans: 3
  plan_timeout_s: 10.0
  # Lookahead, move_base status timeout, pause limit, zero twist and planner link: see spot.yaml.
  lookahead_m: 0.75
  status_timeout_s: 2.0
  resume_within_s: 5.0
  zero_twist_on_stop: true
  link_timeout_s: 2.0
  link_resume_within_s: 20.0
