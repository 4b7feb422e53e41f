# The hand of design §1: the paper's sensor numbers, our geometry and actuation (every key and
# its unit: docs/configuration.md). Its palm pins the object's height, and its fingertips meet
# the object at a wide angle (hand=paper before decision 0022).
defaults:
  - hand_schema
  - _self_
name: pinning
