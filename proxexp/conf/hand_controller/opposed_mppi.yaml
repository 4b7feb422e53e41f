# @package _global_
# MPPI on hand=opposed. Its fingertips alone hold the object, and with the paper hand's
# 0.3 rad most failures were pushes that squeezed the object out between them; a wider
# search of the motor targets keeps it more often (measurements: docs/tuning.md).
controller:
  motor_noise_sigma_rad: 0.7
