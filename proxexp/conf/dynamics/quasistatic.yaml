# The batched quasi-static planar model (proxexp/dynamics) that both MPPI's rollouts and the
# particle filter's motion model run: sub-step, contact tolerance, and its friction beliefs.
defaults:
  - dynamics_schema
  - _self_
name: quasistatic
