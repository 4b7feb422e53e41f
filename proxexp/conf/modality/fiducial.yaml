# The external fiducial tracker: no filter, the controller uses the tracked pose.
defaults:
  - modality_schema
  - _self_
name: fiducial
estimator: fiducial
truncate_mm: null
