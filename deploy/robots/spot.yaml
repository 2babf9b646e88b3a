# Robot profile: Boston Dynamics Spot driven through its ROS 1 driver (spot_ros) and move_base.
# Read by `robot-adapter --robot spot` (built into the binary; `--profile FILE` loads an edited
# copy) and by the mock robot. Units: metres, seconds, radians.
#
# Sources:
# - frames and topics: heuristicus/spot_ros (ROS 1, Noetic): spot_driver/launch/driver.launch,
#   src/spot_driver/spot_ros.py, config/twist_mux.yaml. Odometry /spot/odometry has frame_id
#   `vision` (default `mode_parent_odom_tf: vision`) and child `body`. twist_mux takes
#   bluetooth_teleop/cmd_vel (priority 9), twist_marker_server/cmd_vel (8) and `cmd_vel`, its
#   `external` input (1), and outputs /spot/cmd_vel: navigation goes into the external input so
#   that the joystick always wins.
# - size: Spot SDK "About Spot" (spot-sdk docs, concepts/about_spot): 1100 mm x 500 mm, so the
#   circumscribed radius is sqrt(0.55^2 + 0.25^2) = 0.60 m.
# - speed limits: spot_ros launch defaults max_linear_velocity_x/y = 0.5 m/s and
#   max_angular_velocity_z = 0.5 rad/s (the hardware allows 1.6 m/s).
# - move_base action interface, and its own /move_base_simple/goal subscription that our goal
#   topic must avoid: ros-planning/navigation, move_base.cpp.
robot: spot
# Zenoh robot id (vitastar/robot/<id>/...); `--robot-id` overrides it.
robot_id: spot
frames:
  map: map
  odom: vision
  base: body
topics:
  # Our goals (geometry_msgs/PoseStamped, map frame): RViz's "2D Nav Goal" with
  # deploy/rviz/vit_astar.rviz. Never move_base_simple/goal or a move_base action topic (refused):
  # move_base would drive the robot with its own planner as well.
  goal: /vit_astar/goal
  # Namespace of the move_base action server (goal, cancel, status, feedback, result).
  move_base: /move_base
  # Our global plan (nav_msgs/Path, latched) for RViz and for a global-planner plugin.
  plan: /vit_astar/global_plan
  # The occupancy map (nav_msgs/OccupancyGrid, latched, map_server semantics).
  map: /map
  # move_base's global costmap (nav_msgs/OccupancyGrid published by costmap_2d: 0..100 with 99
  # inscribed, 100 lethal, -1 unknown) and, on `<costmap>_updates`, its partial updates
  # (map_msgs/OccupancyGridUpdate); planned on instead of `map` with `map.source: costmap`.
  costmap: /move_base/global_costmap/costmap
  # The robot pose we publish for the navigation stack (geometry_msgs/PoseWithCovarianceStamped,
  # the message amcl publishes on /amcl_pose); empty: not published.
  pose_out: /vit_astar/robot_pose
  # nav_msgs/GetPlan answered with ViT-A* plans (start and goal in the map frame), the standard
  # global-planner service; empty: not served.
  make_plan: /vit_astar/make_plan
  # A stop (std_msgs/Empty): the running goal and its move_base goal are cancelled and the
  # robot stopped, e.g. `rostopic pub -1 /vit_astar/cancel std_msgs/Empty "{}"`; empty: not
  # subscribed. The same on Zenoh: `vitastar robot cancel <id>`.
  cancel: /vit_astar/cancel
  # Where move_base's velocity commands go: twist_mux's `external` input (priority 1, below the
  # joysticks; twist_mux outputs /spot/cmd_vel). Velocities do not pass through the adapter; it
  # publishes one zero twist here when it stops the robot (execution.zero_twist_on_stop).
  cmd_vel: /cmd_vel
localisation:
  # Motion-capture driver (`--localisation` overrides it):
  # - phasespace-sdk: PhaseSpace's example node (OWL SDK psnode), `phasespace/Rigids` on
  #   /phasespace_rigids, raw OWL millimetres, y-up tracking frame; no stamp (arrival time).
  # - phasespace-msgs: `phasespace_msgs/Rigids` (std_msgs/Header) on /phasespace/rigids,
  #   metres, z up; staleness from its stamp.
  # - pose-stamped: geometry_msgs/PoseStamped (vrpn_client_ros, mocap_optitrack), default
  #   topic /vrpn_client_node/<robot>/pose; staleness from its stamp.
  # - tf: the transform tf_parent -> tf_child on /tf (default odom -> robot, as PhaseSpace's
  #   node broadcasts it); staleness from its stamp.
  driver: phasespace-sdk
  # topic: /phasespace_rigids        # absent: the driver's default topic
  # Rigid body id of the tracker mounted on the robot (the two PhaseSpace drivers).
  rigid_id: 1
  # tf_parent: odom                  # the tf driver's frame pair
  # tf_child: robot
  # Units and axes of the tracking frame; absent: the driver's (phasespace-sdk: scale 0.001,
  # i.e. millimetres, and y_up; the others: 1.0 and z_up). y_up is PhaseSpace's native frame,
  # turned into REP 103 by +90 degrees about x: (x, y, z)_map = (x, -z, y)_tracking.
  # scale: 0.001
  # axes: y_up
  # Pose of the tracking frame in the map frame after the axis change (x, y, z in metres,
  # yaw in radians).
  offset: { x: 0.0, y: 0.0, z: 0.0, yaw: 0.0 }
  # Tracker -> base mount offset: the base's pose in the rigid body's frame after the axis
  # change (x, y, z in metres; roll, pitch, yaw in radians). Measure it on the robot.
  mount: { x: 0.0, y: 0.0, z: 0.0, roll: 0.0, pitch: 0.0, yaw: 0.0 }
  # A pose older than this is stale: no goal is sent and a running goal is paused. Measured
  # from the message stamp where the driver sends one, else from its arrival.
  stale_after_s: 0.5
  # A stamp at most this far in the future (clock skew between hosts) counts as "now"; further
  # ahead the sample is refused. Seconds.
  max_clock_skew_s: 0.1
  # Publish map -> odom on /tf (as amcl does) so that map -> base is the motion-capture pose,
  # given the robot's own odom -> base (frames above) on /tf. false (or --no-map-odom-tf) for
  # labs that run their own localisation.
  map_odom_tf: true
map:
  # Zenoh map id under which the ROS /map is put to map-ingest.
  map_id: spot-map
  # Occupancy threshold in percent (paper eq. 6): p >= threshold is an obstacle.
  threshold: 65.0
  # What unknown (-1) cells become: occupied, free or unknown (left to the planner).
  unknown: occupied
  # Extra clearance added to the footprint radius when the map is inflated (gait sway).
  inflation_margin_m: 0.10
  # How plans cost the map (vitastar_proto::cost):
  # - costmap (default): the map goes to map-ingest as a costmap_2d costmap, so plans keep
  #   clear of walls and pass doors: lethal cells (occupancy >= threshold; unknown cells as
  #   `unknown` says), 253 within the inscribed radius (footprint_width_m / 2 = 0.25 m), then
  #   costs 252 * exp(-cost_scaling_factor * (d - inscribed)) up to the inflation radius
  #   (footprint_radius_m + inflation_margin_m = 0.70 m), searched with ROS global_planner's
  #   step costs (neutral cost 50, cost factor 3);
  # - binary: obstacles grown by the inflation radius, octile lengths (closes doors narrower
  #   than twice the inflation radius, 1.4 m here).
  cost_model: costmap
  # Decay rate of the costs beyond the inscribed radius, per metre (costmap_2d's default 10).
  cost_scaling_factor: 10.0
  # Which ROS map is planned on: `map` (topics.map, thresholded and inflated as above) or
  # `costmap` (topics.costmap, move_base's global costmap and its updates, planned on with its
  # own costs; threshold, unknown and the radii play no part).
  source: map
  # Shortest time between two uploads of the ROS map, seconds: maps arriving sooner (a global
  # costmap's updates) are merged and the latest goes up when it is over. Each upload is a new
  # revision and re-plans a running goal (counted against execution.max_replans).
  min_upload_interval_s: 2.0
footprint_radius_m: 0.60
# Footprint width, metres (Spot SDK "About Spot": 500 mm): twice the inscribed radius.
footprint_width_m: 0.50
speed:
  max_vel_x: 0.5
  max_vel_y: 0.5
  max_vel_theta: 0.5
execution:
  # Distance between the waypoints sent to move_base along the plan.
  waypoint_spacing_m: 1.0
  # Planner asked for the plan: vit, cnn or astar.
  planner: vit
  # Goal tolerance sent with the goal (an occupied goal moves to a free cell within it).
  goal_tolerance_m: 0.3
  # No progress of this much...
  blocked_progress_m: 0.2
  # ...within this time means blocked: the goal is cancelled and re-planned.
  blocked_after_s: 10.0
  # Re-plans of one goal before it fails.
  max_replans: 3
  # Time to wait for the planner's answer.
  plan_timeout_s: 10.0
  # The next waypoint goes to move_base once the robot is this close to the current one; the
  # new goal preempts the old, so move_base keeps walking and stops only at the last waypoint.
  lookahead_m: 1.0
  # No move_base status (5 Hz) for this long while a goal runs: move_base is gone, the goal
  # fails and the robot is stopped.
  status_timeout_s: 2.0
  # A goal paused for a stale pose fails after this long instead of resuming later.
  resume_within_s: 5.0
  # Publish a zero twist on topics.cmd_vel when the adapter stops the robot (stop command,
  # SIGINT/SIGTERM, move_base gone).
  zero_twist_on_stop: true
  # The planner link: no answer to the adapter's liveliness query for astar-search's token for
  # this long (the robot link or the planner is down) pauses a running goal: its move_base goal
  # is cancelled and a zero twist published; no plan from before is followed.
  link_timeout_s: 2.0
  # A goal paused for the lost link is planned again from the current pose when the link is
  # back within this long; else it fails (SERVICE_UNAVAILABLE).
  link_resume_within_s: 20.0
