# The physical hand, for backend=real: each value says how to measure it. Not measured yet:
# the values are hand=pinning's until the hand is measured.
defaults:
  - hand_schema
  - _self_
name: lab
simulated_only: false  # the hand on the bench
# Geometry: calipers on the hand, with every joint at 0 (fingers straight, encoders at zero).
base_half_spacing_mm: 100.0  # half the distance between the two base joints' axes
link_lengths_mm: [60.0, 30.0, 30.0]  # joint axis to joint axis; the last to the fingertip arc's centre
finger_mount_deg: [0.0, 0.0]  # each first link's heading at zero joint angles from +y toward
  # the midline [left, right]: protractor against the palm's edge with the finger straight
joint_zero_offsets_deg: [0.0, 0.0, 0.0]  # each joint's bend at its encoder zero [j0, j1, j2]:
  # protractor across the joint at the calibrated zero (docs/hardware.md, calibration)
link_radius_mm: 8.0  # half the links' width in the hand's plane
palm_thickness_mm: 20.0  # the palm's depth along y
palm_surface_mm: 5.0  # palm surface to the line of the base axes along y (negative: below)
hand_height_mm: 40.0  # the hand's plane above the support surface
# Fingertip sensors: from the fingertip's CAD, checked with calipers.
sensors_per_finger: 4
sensor_arc_radius_mm: 15.0  # arc centre to each VL6180X's window
sensor_spacing_deg: 25.0
pdms_thickness_mm: 15.0  # sensor window to the PDMS surface, along the beam
sensor_center_angle_deg: 60.0  # the array's centre normal from the distal link's axis
# ToF: a flat target moved along one beam; the range it last reports and the shortest it can.
tof_max_range_mm: 255.0
tof_min_range_mm: 10.0
tof_rate_hz: 30.0  # the fingertip board's sequence counter per second
# Joints: the hard stops, read on the encoders; the encoder board's sample rate and bits.
joint_min_deg: 0.0
joint_max_deg: 90.0
encoder_rate_hz: 30.0
encoder_bits: 12
# Actuation. Pulley: its diameter / 2. Speed: the Profile Velocity the runner writes.
motor_pulley_radius_mm: 10.0
motor_max_speed_rad_s: 1.0
# Motor range: Present Position from the just-taut tendon to the fingers fully flexed.
motor_min_rad: 0.0
motor_max_rad: 6.0
# Moment arms: motor angle per joint angle while only that joint is free (brakes on the
# others), times the pulley radius.
tendon_moment_arms_mm: [10.0, 8.0, 6.0]
# Tendon: force gauge on the tendon against its stretch with the joints braked.
tendon_stiffness_n_per_m: 3000.0
# Springs: torque (force gauge at a known lever) against joint angle, tendon slack: slope
# and intercept.
spring_stiffness_nm_per_rad: [0.10, 0.08, 0.06]
spring_preload_nm: 0.01
# Damping: the decay of a released joint's swing (encoder log at 30 Hz).
joint_damping_nms_per_rad: 0.05
# Brakes: the torque at which an engaged brake slips (force gauge at a known lever).
brake_holding_torque_nm: 0.5
# Fingertip PDMS: force against indentation (force gauge, calipers); friction: the tilt at
# which the object slides on a fingertip.
fingertip_contact_stiffness_n_per_m: 3000.0
fingertip_contact_damping_ns_per_m: 30.0
fingertip_friction: 0.8
# ToF beam shape (hand.tof): the VL6180X's detection cone, which the filter's expected
# readings cast. Half angle: a thin rod moved across one beam at a known range, from the
# first to the last position that reads it, halved, as an angle. Rays: how finely the
# filter samples that cone (model: line for the paper's single ray).
tof:
  model: cone
  cone_half_angle_deg: 3.0
  cone_rays: 5
