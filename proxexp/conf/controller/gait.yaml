# A contact-mode gait with the estimate as feedback: the box's controller on hand=pinning
# and hand=lab, for the solid palm it requires (decision 0015; its phases: docs/findings.md).
# Brakes: true = engaged, left j0-j2 then right j0-j2; motor targets absolute [rad], left first.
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
  # The distal link curls behind the box's left side. Written for the 60 mm box: for a deeper
  # one, place_on_corner_deg: 38 with a 4 s hook step aims the hook at the estimated corner
  # instead (decision 0017).
  hook:
    brakes: [true, true, false, false, true, true]
    motor_targets_rad: [3.0, 0.3]
  push:                 # the middle joint flexes and pushes the box across
    brakes: [true, false, true, false, true, true]
    motor_targets_rad: [5.0, 0.3]
  # The left finger to the pose beside the box, joint by joint (its brakes and motor are the
  # approach's, so the left half of these is unused); the right finger as in the others.
  place:
    brakes: [true, true, true, false, true, true]
    motor_targets_rad: [0.3, 0.3]
    place_left_at_y_mm: 40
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
  - steps:              # hook and push: lift off before the middle joint straightens
      - {mode: hook, duration_s: 2.0}
      - {mode: push, duration_s: 2.0}
      - {mode: straighten_distal, duration_s: 2.0}
      - {mode: straighten_proximal, duration_s: 2.0}
      - {mode: straighten_middle, duration_s: 2.0}
      - {mode: set_proximal, duration_s: 2.0}
    max_repeats: 2
  - steps:              # place and push, until the trial ends
      - {mode: place, duration_s: 3.0}
      - {mode: straighten_distal, duration_s: 3.0}
stop_past_goal_mm: 5.0
resume_short_mm: 5.0
