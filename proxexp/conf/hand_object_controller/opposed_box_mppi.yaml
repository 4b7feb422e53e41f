# @package _global_
# MPPI on hand=opposed holding a box: all nine braking configurations, as the paper's.
# hand_controller/opposed_mppi.yaml's four (no middle joint free) were chosen on the cylinder;
# with the box they cost successes: proximity on tuning seeds 100-108, 1 of 9 with the four
# against 6 of 9 with all nine (README, "The box").
controller:
  brake_configs: null
  rollouts: 297
