# @package _global_
# The task beyond one pose on hand=pinning: 3 starts x 3 goals x radii 30, 40, 50 mm, 2 trials
# each per modality, shorter pairs than hand=opposed's (validation refuses any it cannot do).
defaults:
  - override /hand: pinning
trials: 2
hydra:
  mode: MULTIRUN
  sweep:
    dir: results/sweeps/workspace_pinning_${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}_${modality.name}_r${object.radius_mm}
  sweeper:
    params:
      modality: fiducial,proximity,tactile
      task.start_mm: "[-25,55],[-20,60],[-10,55]"
      task.goal_mm: "[25,55],[20,60],[10,55]"
      object.radius_mm: 30,40,50
