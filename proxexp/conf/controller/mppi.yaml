# Hybrid MPPI of SPEC §4: 297 rollouts (33 per braking configuration, all nine searched), T = 10, 5 Hz.
defaults:
  - mppi_schema
  - _self_
name: mppi
