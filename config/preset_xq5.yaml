# The Blue Whale XQ-5 base of the paper's real experiments (Table 5, Section 4.2).
# Table 5 gives v_max, omega_max and the sampling time; the rest is chosen here and
# documented per line. Numbers may be written as expressions of pi. Units: m, s, rad.
robot:
  name: xq5
  v_min: 0.0            # forward only; recovery may back up on its own
  v_max: 0.4            # Table 5: v_max 0.4 m/s
  w_max: pi/6           # Table 5: omega_max pi/6 rad/s (range [-w_max, w_max])
  dt: 0.3               # Table 5: sampling time 0.3 s = control period
  acc_v_max: 0.5        # chosen: 0.5 m/s^2, a window of +/-0.15 m/s per 0.3 s step
  acc_w_max: 1.5        # chosen: 1.5 rad/s^2, a window of +/-0.45 rad/s per step
  v_resolution: 0.02    # chosen: 16 linear samples across the window
  w_resolution: pi/60   # chosen: 3 deg/s, ~18 angular samples across the window
  predict_time: 3.0     # chosen: 3 s horizon (1.2 m at v_max)
  radius: 0.25          # chosen: the XQ-5 disc, ~0.5 m across
dwa:
  alpha: 0.15           # heading weight (the paper's robot: 0.06, Section 4.1.2): the
                        # slow-turning XQ-5 needs more heading to take corners without
                        # overshooting (sim campaign, 60 runs: p10 efficiency 0.56 at 0.06,
                        # 0.67 at 0.15 with predict_time 2)
  beta: 0.20            # paper's tuned weights (Section 4.1.2)
  gamma: 0.25
  theta: 2.0            # 0 = traditional DWA
  predict_time: 2.0     # rollout horizon [s] (the robot's 3 s otherwise): 0.8 m at v_max, so
                        # the heading is judged where the arc is within reach of a key point
  sim_dt: 0.1           # rollout step [s], finer than the 0.3 s control period
  dist_cap: 0.5         # clearance [m] above which space counts as open
  obstacle_radius: 0.05 # radius [m] given to each sensed obstacle point (safety margin)
  smoothing: none       # 'fox' = Gaussian sigma-smoothing over the (v, w) grid
