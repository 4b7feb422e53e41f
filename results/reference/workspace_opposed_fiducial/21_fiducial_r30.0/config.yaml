hand:
  name: opposed
  simulated_only: true
  base_half_spacing_mm: 85.0
  link_lengths_mm:
  - 40.0
  - 20.0
  - 45.0
  link_radius_mm: 8.0
  finger_mount_deg:
  - -65.0
  - -65.0
  joint_zero_offsets_deg:
  - 0.0
  - 0.0
  - 0.0
  palm_thickness_mm: 20.0
  palm_surface_mm: -40.0
  hand_height_mm: 40.0
  sensors_per_finger: 4
  sensor_arc_radius_mm: 15.0
  sensor_spacing_deg: 25.0
  pdms_thickness_mm: 15.0
  sensor_center_angle_deg: 20.0
  tof_max_range_mm: 255.0
  tof_min_range_mm: 10.0
  tof_rate_hz: 30.0
  joint_min_deg: 0.0
  joint_max_deg: 90.0
  encoder_rate_hz: 30.0
  encoder_bits: 12
  motor_pulley_radius_mm: 10.0
  motor_max_speed_rad_s: 0.5
  motor_min_rad: 0.0
  motor_max_rad: 6.0
  tendon_moment_arms_mm:
  - 10.0
  - 8.0
  - 6.0
  tendon_stiffness_n_per_m: 3000.0
  spring_stiffness_nm_per_rad:
  - 0.1
  - 0.08
  - 0.06
  spring_preload_nm: 0.01
  joint_damping_nms_per_rad: 0.05
  brake_holding_torque_nm: 0.5
  fingertip_contact_stiffness_n_per_m: 3000.0
  fingertip_contact_damping_ns_per_m: 30.0
  fingertip_friction: 0.8
  tof:
    model: cone
    cone_half_angle_deg: 3.0
    cone_rays: 5
backend:
  name: sim
  timestep_s: 0.004166666666666667
  solver_iterations: 50
  tof:
    sigma_mm: 1.5
    offset_sigma_mm: 0.0
    outlier_prob: 0.01
    dropout_prob: 0.01
  encoder_noise_deg: 0.0
  fiducial:
    sigma_mm: 0.5
    latency_s: 0.05
    rate_hz: 30.0
    theta_sigma_deg: 1.0
  link_mass_kg: 0.05
  link_inertia_kg_m2: 0.0005
  fingertip_mass_kg: 0.02
  fingertip_height_mm: 30.0
  link_friction: 0.05
  contact_distance_mm: 0.5
  solid_palm: true
task:
  name: paper
  object_mass_kg: 0.15
  start_mm:
  - -15.0
  - 40.0
  goal_mm:
  - 30.0
  - 55.0
  support_friction: 0.3
  placement_sigma_mm: 2.0
  placement_theta_sigma_deg: 2.0
  friction_rel_sigma: 0.1
  success_tol_mm: 1.0
  timeout_s: 60.0
  approach_timeout_s: 10.0
object:
  name: cylinder
  height_mm: 140.0
  radius_mm: 30.0
modality:
  name: fiducial
  estimator: fiducial
  truncate_mm: null
  kf_accel_sigma_mps2: 0.05
  kf_compensate_latency: false
filter:
  name: pf
  particles: 1000
  sigma_mm: 5.0
  w_hit: 0.95
  w_rand: 0.05
  expected_model: cone
  resample_ess_fraction: 0.5
  roughening_mm: 0.3
  init_spread_mm: 3.0
  motion_noise_mm: 0.3
  motion_noise_rel: 0.5
  overlap_penalty: false
  overlap_tolerance_mm: 3.0
  overlap_sigma_mm: 1.0
  overlap_reject_mm: 10.0
  recovery: true
  recovery_alpha_slow: 0.01
  recovery_alpha_fast: 0.3
  recovery_spread_mm: 30.0
  init_spread_deg: 3.0
  motion_noise_deg: 0.3
  roughening_deg: 0.3
  recovery_spread_deg: 10.0
dynamics:
  name: quasistatic
  substep_s: 0.025
  contact_tolerance_mm: 0.5
  palm_friction: 0.05
  tip_friction: 0.0
  tip_stick: false
  contact: joint
  support_friction: null
  contact_stiffness_n_per_m: null
  joint_damping_nms_per_rad: null
controller:
  name: mppi
  rollouts: 297
  horizon: 10
  lambda_: 0.1
  c_contact: 0.1
  c_goal: 200.0
  goal_height_weight: 0.0
  brake_configs: null
  switch_threshold: 0.25
  rate_hz: 5.0
  motor_noise_sigma_rad: 0.7
  regrasp:
    after_s: null
    progress_mm: 2.0
    open_tol_deg: 5.0
    open_max_s: 3.0
    max_count: 3
draws:
  object_scale: null
  placement_sigma_scale: null
  support_friction_scale: null
  start_region_mm: null
  goal_region_mm: null
  max_draws: 200
trials: 30
first_trial: 0
seed: 0
trial_abort: next
