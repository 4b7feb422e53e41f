# @package _global_
# Objects of other sizes (the paper's future work): radius 32 to 44 mm, which both hands grasp
# at the paper's start (validation refuses below 26 and above 50 mm on the default hand,
# hand=opposed, and below 32 and above 45 mm on hand=pinning), 5 trials each.
trials: 5
hydra:
  mode: MULTIRUN
  sweep:
    dir: results/sweeps/object_radius_${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}_${modality.name}_r${object.radius_mm}
  sweeper:
    params:
      modality: proximity,tactile,fiducial
      object.radius_mm: 32,36,40,44
