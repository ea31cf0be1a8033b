# fusion_nav ROS 2 parameters (params-file format: <node name>: ros__parameters: ...).
# Use:  ros2 run fusion_nav global_planner --ros-args --params-file config/fusion_nav.yaml
# scripts/launch.py passes this file to every node and adds -p overrides (map, start, seed...).
# Every node also takes use_sim_time (the launcher sets it true for all but sim_base, which
# publishes /clock). Floats must be written with a decimal point (4.0, not 4).

map_loader:
  ros__parameters:
    yaml_filename: "maps/paper_30x30.yaml"  # Nav2 map YAML; set at run time to reload the map
    frame_id: "map"                         # frame of the published OccupancyGrid
    topic_name: "/map"                      # latched (reliable + transient local, depth 1)
    service_name: "/map_server/map"         # nav_msgs/srv/GetMap, as Nav2's map_server

sim_base:
  ros__parameters:
    map_yaml: "maps/paper_30x30.yaml"  # world map (may differ from the planner's map)
    preset: "xq5"                      # robot preset: paper | xq5 | path/to/preset.yaml
    initial_pose: [5.0, 2.0, 1.57]     # x [m], y [m], yaw [rad] in map (= odom in simulation)
    # Unknown obstacles given explicitly (flat lists; leave out when none):
    # circles: [x, y, r, ...]   boxes: [xmin, ymin, xmax, ymax, ...]   moving: [x, y, r, vx, vy, ...]
    random_obstacles: 0                # unknown squares dropped on the path to obstacle_goal (Table 4)
    random_moving: 0                   # moving discs crossing that path
    obstacle_goal: [23.0, 25.0]        # the goal whose planned path the random obstacles go on
    obstacle_size: 1.0                 # side of a random square [m]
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
    cmd_vel_stamped: false             # geometry_msgs/TwistStamped on /cmd_vel instead of Twist
    truth_rate: 5.0                    # /sim/obstacles MarkerArray [Hz]
    odom_frame: "odom"
    base_frame: "base_link"
    scan_frame: "base_scan"            # the lidar sits at the robot centre

global_planner:
  ros__parameters:
    algorithm: "adaptive"              # adaptive (the paper's A*, eq. 3-5) | astar (eq. 1-2)
    heuristic: "euclidean"             # euclidean (the paper's) | octile
    corner_cutting: false              # diagonal steps past a blocked corner
    robot_radius: 0.25                 # [m] (XQ-5 disc)
    inflation: 0.05                    # extra clearance on top of robot_radius [m]
    allow_unknown: false               # plan through unknown cells
    dp_threshold: -1.0                 # Douglas-Peucker threshold [m]; < 0: the core default
    smoothing: true                    # cubic B-spline smoothing (eq. 16-17)
    goal_tolerance: 0.5                # occupied goal -> nearest free cell within this [m]
    plan_spacing: 0.1                  # /plan point spacing [m] (rclpy is slow with long Paths); 0: every B-spline sample
    replan_period: 0.0                 # periodic replanning [s]; 0: only on events
    replan_min_interval: 1.0           # at least this long between obstacle replans [s]
    max_replan_failures: 3             # failed replans (old plan kept) before the goal fails
    input_wait: 5.0                    # a goal waits this long for the map and the first pose [s, wall]
    global_frame: "map"
    map_topic: "/map"
    map_occupied_threshold: 65         # OccupancyGrid values >= this are obstacles
    pose_topic: "/odom"                # robot pose source
    pose_type: "odometry"              # odometry | pose_with_covariance (e.g. /amcl_pose)
    use_scan: true                     # obstacle layer from /scan (mark hits, clear beams)
    scan_topic: "/scan"
    obstacle_mark_range: 6.0           # [m]
    obstacle_clear_range: 8.0          # [m]
    obstacle_static_tolerance: 0.05    # returns this close to a map obstacle are that obstacle [m]
    path_check_distance: 6.0           # look this far ahead on the plan for new obstacles [m]

local_planner:
  ros__parameters:
    preset: "xq5"                      # robot + DWA preset: paper | xq5 | path (alpha, beta, gamma, theta...)
    control_period: 0.0                # [s]; <= 0: the preset's dt (Table 3: 0.1 s, XQ-5: 0.3 s)
    odom_timeout: 0.5                  # zero velocity when /odom is older [s]
    scan_timeout: 1.0                  # zero velocity when /scan is older [s]
    xy_goal_tolerance: 0.25            # [m]
    yaw_goal_tolerance: 0.25           # [rad], when the goal has a yaw
    use_goal_yaw: true                 # turn to the goal's yaw at the end
    cmd_vel_stamped: false             # TwistStamped instead of Twist
    blocked_timeout: 30.0              # blocked this long without a new plan: failed [s]
    publish_candidates: false          # DWA arcs as MarkerArray on /local_plan_candidates
    max_candidates: 40
    base_frame: "base_link"
    global_frame: "map"
