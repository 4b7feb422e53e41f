# @package _global_
# MPPI on hand=opposed. Its fingertips alone hold the object, and with the paper hand's
# 0.3 rad most failures were pushes that squeezed the object out between them; a wider
# search of the motor targets keeps it more often (measurements: docs/tuning.md).
# The goal distance across the hand only (goal_height_weight 0), which is what success
# measures: this hand holds the object off the palm, so unlike the paper's its height varies,
# and even its successes end 4 mm below the goal's height in the median. Fiducial on tuning
# seeds 100-219: 102 of 120 against the Euclidean distance's 85 (docs/tuning.md).
# Only the four braking configurations whose free joints are a proximal or a distal one
# (0, 2, 6, 8: 3 * left free joint + right free joint), never a middle joint: a freed middle
# joint curls its fingertip down and presses the object toward the palm, where no fingertip
# reaches it again. The paper's budget of rollouts, shared by four (74 each): fiducial on
# tuning seeds 100-399 succeeded in 279 of 300 trials against 240 with all nine
# (docs/tuning.md). hand=paper keeps the paper's Euclidean distance and all nine.
controller:
  motor_noise_sigma_rad: 0.7
  goal_height_weight: 0.0
  brake_configs: [0, 2, 6, 8]
  rollouts: 296
