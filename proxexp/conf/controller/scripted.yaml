# A fixed sequence of (brakes, motor targets, duration) steps after first contact, to drive
# and inspect the world without MPPI. Brakes: true = engaged, order left j0-j2, right j0-j2;
# motor targets are absolute [rad] (the approach leaves both motors near 1.7 rad).
# This default frees each finger's middle joint, pulls the left tendon and lets the right one
# out (pushing the object toward the goal), then holds everything.
defaults:
  - scripted_schema
  - _self_
name: scripted
rate_hz: 5.0
steps:
  - brakes: [true, false, true, true, false, true]
    motor_targets_rad: [2.0, 1.6]
    duration_s: 2.0
  - brakes: [true, false, true, true, false, true]
    motor_targets_rad: [2.3, 1.4]
    duration_s: 2.0
  - brakes: [true, true, true, true, true, true]
    motor_targets_rad: [2.3, 1.4]
    duration_s: 1.0
