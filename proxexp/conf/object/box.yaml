# An upright box (the paper's Fig. 2: flat sides), width along the hand's x axis.
defaults:
  - box_schema
  - _self_
name: box
