# The particle filter on the full ToF range.
defaults:
  - modality_schema
  - _self_
name: proximity
estimator: particle_filter
truncate_mm: null
