# fusion_nav ROS 2 parameters (params-file format: <node name>: ros__parameters: ...).
# The keys are /**/<node name> so they apply in any namespace (a plain "global_planner:" key
# matches only /global_planner, not /robot1/global_planner); /robot1/global_planner: ... would
# set one robot's node only.
# Use:  ros2 run fusion_nav global_planner --ros-args --params-file config/fusion_nav.yaml
# scripts/launch.py passes this file to every node and adds -p overrides (map, start, seed...).
# Every node also takes use_sim_time (the launcher sets it true for all but sim_base, which
# publishes /clock). Floats must be written with a decimal point (4.0, not 4).

/**/map_loader:
  ros__parameters:
    yaml_filename: "maps/paper_30x30.yaml"  # Nav2 map YAML; set at run time to reload the map
    frame_id: "map"                         # frame of the published OccupancyGrid
    topic_name: "map"                      # latched (reliable + transient local, depth 1)
    service_name: "map_server/map"         # nav_msgs/srv/GetMap, as Nav2's map_server

/**/sim_base:
  ros__parameters:
    map_yaml: "maps/paper_30x30.yaml"  # world map (may differ from the planner's map)
    preset: "xq5"                      # robot preset: paper | xq5 | path/to/preset.yaml
    initial_pose: [5.0, 2.0, 1.57]     # x [m], y [m], yaw [rad] in map (= odom in simulation)
    # Unknown obstacles given explicitly (flat lists; leave out when none):
    # circles: [x, y, r, ...]   boxes: [xmin, ymin, xmax, ymax, ...]   moving: [x, y, r, vx, vy, ...]
    random_obstacles: 0                # unknown squares dropped on the path to obstacle_goal (Table 4)
    random_moving: 0                   # moving discs crossing that path
    obstacle_goal: [23.0, 25.0]        # the goal whose planned path the random obstacles go on
    obstacle_size: 0.0                 # side of a random square [m]; 0: the core default (map resolution, at least 0.5 m)
    moving_speed: 0.3                  # [m/s]
    moving_radius: 0.3                 # [m]
    seed: 0                            # random obstacles and lidar noise
    lidar_beams: 360                   # over a full turn
    lidar_range_min: 0.15              # [m]
    lidar_range_max: 12.0              # [m]
    scan_rate: 10.0                    # /scan [Hz]
    range_noise: 0.0                   # Gaussian range noise std [m]
    odom_rate: 50.0                    # /odom [Hz] = physics step
    real_time_factor: 1.0              # simulated seconds per wall second
    publish_clock: true                # drive /clock; false: wall time at factor 1
    cmd_timeout: 0.5                   # stop when no /cmd_vel for this long [s]
    scan_dropout: [0.0, 0.0]           # fault injection: no /scan for [t_start, duration] simulated s (0: off)
    cmd_vel_stamped: false             # geometry_msgs/TwistStamped on /cmd_vel instead of Twist
    truth_rate: 5.0                    # /sim/obstacles MarkerArray [Hz]
    odom_frame: "odom"
    base_frame: "base_link"
    scan_frame: "base_scan"            # the lidar sits at the robot centre

# global_planner and local_planner declare one parameter per field of the core's config
# dataclasses, with the defaults and descriptions given there (one default, one place):
#   global_planner: fusion_nav/core/navigation/config.py PlannerConfig, NavigatorConfig,
#                   ObstacleLayerConfig (prefix obstacle_) and TrackerConfig (prefix tracker_:
#                   the obstacle layer's tracker of moving obstacles), plus NODE_PARAMS in
#                   fusion_nav/nodes/global_planner.py (preset, robot_radius, frames, topics)
#   local_planner:  fusion_nav/core/control/controller.py ControllerConfig,
#                   fusion_nav/core/navigation/config.py SupervisorConfig and TrackerConfig
#                   (prefix tracker_; set tracker_* under /**: to give both nodes the same),
#                   plus NODE_PARAMS in
#                   fusion_nav/nodes/local_planner.py (preset, control_period, topics)
# Set any of them here to override the default; invalid values are refused at start-up and on
# `ros2 param set` with the reason.
/**/global_planner:
  ros__parameters:
    preset: "xq5"                      # the robot radius comes from the preset (XQ-5: 0.25 m)
    algorithm: "adaptive"              # adaptive (the paper's A*, eq. 3-5) | astar (eq. 1-2)
                                       # | alt (optimal, fast on big maps, docs/scaling.md)
                                       # | jps (optimal, fast on open maps) | adaptive_jps
    pose_topic: "odom"                 # robot pose source (the local planner uses the same)
    pose_type: "odometry"              # odometry | pose_with_covariance (e.g. amcl_pose)

/**/local_planner:
  ros__parameters:
    preset: "xq5"                      # robot + DWA preset: paper | xq5 | path (alpha, beta, gamma, theta...)
    pose_topic: "odom"
    pose_type: "odometry"
