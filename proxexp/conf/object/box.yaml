# An upright box (the paper's Fig. 2: flat sides), width along the hand's x axis.
# It comes with its own controller, the contact-mode gait (conf/controller/gait.yaml), not
# MPPI: on hand=paper MPPI with the paper's model moved it 14 ± 7 mm of the 90 and never to the
# goal, in 0 of 70 trials (README, "The box"). `controller=mppi` on the command line runs MPPI
# on it; hand=opposed needs that, since the gait's modes are written for hand=paper.
defaults:
  - box_schema
  - override /controller@_global_.controller: gait
  - _self_
name: box
