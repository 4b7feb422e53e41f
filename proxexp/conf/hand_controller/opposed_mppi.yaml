# @package _global_
# MPPI on hand=opposed, added when that hand meets controller=mppi: a wider motor search, the
# goal distance across the hand, and a model of 0.025 s sub-steps whose fingertip contacts
# are solved with their friction (decisions 0009, 0014 and 0024).
controller:
  motor_noise_sigma_rad: 0.7  # hand=pinning's 0.3 squeezed the object out (decision 0009)
  goal_height_weight: 0.0  # across the hand only, what success measures (decision 0009)
dynamics:
  substep_s: 0.025  # MPPI's and the filter's model: foresees half a push (decision 0014)
  contact: joint  # holds what the world holds, pushes about as far (decisions 0023, 0024)
