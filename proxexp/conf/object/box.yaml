# An upright box (the paper's Fig. 2: flat sides), width along the hand's x axis; it brings the
# gait on hand=pinning and hand=lab (decision 0015), hand=opposed names MPPI again.
defaults:
  - box_schema
  - override /controller@_global_.controller: gait
  - _self_
name: box
