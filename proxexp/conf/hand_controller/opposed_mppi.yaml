# @package _global_
# MPPI on hand=opposed. Its fingertips alone hold the object, and the failures of the
# paper's 0.3 rad were pushes that squeezed the object out between them; a wider search of
# the motor targets finds the moves that keep it (fiducial, seeds 100-119: 12/20 at 0.3,
# 16/20 at 0.5, 17/20 at 0.7 and 1.0; 18/20 at 0.7 on seeds 120-139; docs/tuning.md).
controller:
  motor_noise_sigma_rad: 0.7
