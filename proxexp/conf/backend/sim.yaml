# PyBullet world, headless (p.DIRECT). Noise of the ToF modules, encoders and the tracker.
defaults:
  - sim_schema
  - _self_
name: sim
