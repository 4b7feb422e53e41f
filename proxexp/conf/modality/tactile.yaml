# The tactile baseline: real and expected readings above d_tact_max = 18 mm become 18 mm.
defaults:
  - modality_schema
  - _self_
name: tactile
estimator: particle_filter
truncate_mm: 18.0
