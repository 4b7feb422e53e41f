# A contact-mode gait for the box on hand=paper, with the estimate as feedback
# (docs/tuning.md, "A gait with feedback for the box on hand=paper"). The left finger strokes
# the box's top face toward the midline, lifts off one joint at a time, then hooks its distal
# link behind the box's left side and pushes with the middle joint: twice with the fingertip
# lifted off before the middle joint straightens, which keeps the box level, then with the
# middle joint straightening against the box, which shoves it the rest of the way. The right
# finger is let out throughout; its curled fingertip keeps the box from tumbling up it.
# The estimate decides when the strokes end and stops the gait past the goal; the pushes are
# counted, since near the goal the filter's estimate ran up to 17 mm ahead of the box and
# a threshold on it switched too early. Chosen on tuning seeds 100-129.
# NOT A SOLUTION YET: its hooks and pushes put the left fingertip 41-49 mm into the palm,
# which the simulated hand lets it pass through (the palm is every link's parent, and PyBullet
# leaves parents out of a body's self-collision). With the palm made solid (branch palm-solid)
# it succeeded in 2 of 30 tuning trials (docs/tuning.md). It is here as the controller a gait
# for a solid palm would run on.
# Brakes: true = engaged, order left j0-j2, right j0-j2; motor targets are absolute [rad],
# left then right.
defaults:
  - gait_schema
  - _self_
name: gait
rate_hz: 5.0
modes:
  stroke:               # left proximal joint free: the fingertip drags the box's top face
    brakes: [false, true, true, false, true, true]
    motor_targets_rad: [4.0, 0.3]
  release:              # middle and distal free: the finger lets go without dragging it back
    brakes: [true, false, false, false, true, true]
    motor_targets_rad: [0.5, 0.3]
  straighten_distal:
    brakes: [true, true, false, false, true, true]
    motor_targets_rad: [0.3, 0.3]
  straighten_proximal:
    brakes: [false, true, true, false, true, true]
    motor_targets_rad: [0.3, 0.3]
  straighten_middle:
    brakes: [true, false, true, false, true, true]
    motor_targets_rad: [0.3, 0.3]
  set_proximal:         # the proximal joint flexed a little, to reach behind the box
    brakes: [false, true, true, false, true, true]
    motor_targets_rad: [1.0, 0.3]
  hook:                 # the distal link curls behind the box's left side
    brakes: [true, true, false, false, true, true]
    motor_targets_rad: [3.0, 0.3]
  push:                 # the middle joint flexes and pushes the box across
    brakes: [true, false, true, false, true, true]
    motor_targets_rad: [5.0, 0.3]
phases:
  - steps:              # the first stroke, from the start
      - {mode: stroke, duration_s: 5.0}
  - steps:              # more strokes until the box is near the midline
      - {mode: release, duration_s: 4.0}
      - {mode: stroke, duration_s: 5.0}
    until_x_mm: -12.0
    max_repeats: 2
  - steps:              # lift the fingertip off, one joint at a time
      - {mode: straighten_distal, duration_s: 2.0}
      - {mode: straighten_proximal, duration_s: 2.0}
  - steps:              # level pushes: lift off before the middle joint straightens
      - {mode: hook, duration_s: 2.0}
      - {mode: push, duration_s: 2.0}
      - {mode: straighten_distal, duration_s: 2.0}
      - {mode: straighten_proximal, duration_s: 2.0}
      - {mode: straighten_middle, duration_s: 2.0}
      - {mode: set_proximal, duration_s: 2.0}
    max_repeats: 2
  - steps:              # shoves, until the trial ends: the middle joint straightens against the box
      - {mode: hook, duration_s: 2.0}
      - {mode: push, duration_s: 2.0}
      - {mode: straighten_distal, duration_s: 2.0}
      - {mode: straighten_middle, duration_s: 4.0, ramp_s: 4.0}
      - {mode: straighten_proximal, duration_s: 2.0}
      - {mode: set_proximal, duration_s: 2.0}
stop_past_goal_mm: 5.0
resume_short_mm: 5.0
