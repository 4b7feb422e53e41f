# A hand whose fingertips meet the object from nearly opposite sides, off the palm, so the
# paper's "above or below the diameter" ambiguity can arise (geometry: decision 0010).
defaults:
  - hand_schema
  # MPPI drives this hand whatever the object: the gait that object=box names is written
  # for hand=pinning's geometry. Listed after the object in config.yaml, so this one wins.
  - override /controller@_global_.controller: mppi
  - _self_
name: opposed
simulated_only: true  # no such hand is built: backend=real refuses it
base_half_spacing_mm: 85.0
finger_mount_deg: [-65.0, -65.0]
link_lengths_mm: [40.0, 20.0, 45.0]
sensor_center_angle_deg: 20.0
# 40 mm below the bases: a 50 mm object 35 mm above them still clears it by 25 mm, and no
# grasp of the scan's places needs a finger below it.
palm_surface_mm: -40.0
# Slower than hand=pinning's 1 rad/s: the opposed fingertips fling the object across the hand
# when a released tendon lets one finger go (decision 0002).
motor_max_speed_rad_s: 0.5
