# @package _global_
# MPPI on hand=opposed, added when that hand meets controller=mppi: a wider motor search, the
# goal distance across the hand, and 0.025 s model sub-steps (decisions 0009 and 0014).
controller:
  motor_noise_sigma_rad: 0.7  # hand=pinning's 0.3 squeezed the object out (decision 0009)
  goal_height_weight: 0.0  # across the hand only, what success measures (decision 0009)
dynamics:
  substep_s: 0.025  # MPPI's and the filter's model: foresees half a push (decision 0014)
