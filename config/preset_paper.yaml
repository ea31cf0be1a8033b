# Robot and DWA parameters of the paper's simulations (Table 3, Section 4.1.2).
# Numbers may be written as expressions of pi. Units: m, s, rad.
robot:
  name: paper
  v_min: 0.0            # forward only; recovery may back up on its own
  v_max: 1.0            # Table 3: v_max 1 m/s
  w_max: 2*pi           # Table 3: omega_max 2*pi rad/s (range [-w_max, w_max])
  v_resolution: 0.03    # Table 3: velocity resolution 0.03 m/s
  w_resolution: pi/24   # Table 3: angular velocity resolution pi/24 rad/s
  acc_v_max: 0.4        # Table 3: a_v,max 0.4 m/s^2
  acc_w_max: 5*pi       # Table 3: a_omega,max 5*pi rad/s^2
  dt: 0.1               # Table 3: time step 0.1 s (control period and rollout step)
  predict_time: 3.0     # DWA horizon [s] (not in the paper; the usual value of the MATLAB/Python DWA)
  radius: 0.25          # robot disc [m] (not in the paper; XQ-5 footprint ~0.5 m across)
dwa:
  alpha: 0.06           # heading weight (Section 4.1.2 (1))
  beta: 0.20            # dist weight (Section 4.1.2 (2))
  gamma: 0.25           # velocity weight (Section 4.1.2 (1)-(2))
  theta: 2.0            # trajcost weight (Section 4.1.2 (3)); 0 = traditional DWA
  dist_cap: 0.5         # clearance [m] above which space counts as open
  obstacle_radius: 0.05 # radius [m] given to each sensed obstacle point (safety margin)
  smoothing: none       # 'fox' = Gaussian sigma-smoothing over the (v, w) grid
