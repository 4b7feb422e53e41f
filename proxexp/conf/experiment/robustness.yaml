# @package _global_
# Off the tuned conditions, on the default hand: each trial draws, from its own seed, the
# object's size, the placement error's spread, the support's friction, and its start and goal
# in the hand's workspace (draws are refused and drawn again where validation refuses them).
trials: 30
draws:
  object_scale: [0.75, 1.25]  # the cylinder's radius 30-50 mm, the box's 60-100 by 45-75 mm
  placement_sigma_scale: [0.0, 2.0]  # up to twice the nominal placement error
  support_friction_scale: [0.5, 1.5]  # the support's friction +-50 %
  start_region_mm: [[-50.0, -10.0], [35.0, 65.0]]
  goal_region_mm: [[10.0, 50.0], [35.0, 65.0]]
task:
  friction_rel_sigma: 0.0  # the drawn friction is the trial's own
hydra:
  mode: MULTIRUN
  sweep:
    dir: results/sweeps/robustness_${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}_${modality.name}_${object.name}
  sweeper:
    params:
      modality: fiducial,proximity,tactile
      object: cylinder,box
