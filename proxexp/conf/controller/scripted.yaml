# A fixed sequence of (brakes, motor targets, duration) steps after first contact, to drive
# and inspect the world without MPPI. Brakes: true = engaged; order left j0-j2, right j0-j2.
defaults:
  - scripted_schema
  - _self_
name: scripted
rate_hz: 5.0
steps:
  - brakes: [true, false, true, true, true, false]
    motor_targets_rad: [1.5, 1.0]
    duration_s: 2.0
  - brakes: [true, true, false, true, false, true]
    motor_targets_rad: [1.8, 0.8]
    duration_s: 2.0
