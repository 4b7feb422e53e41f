# @package _global_
# Objects of other sizes (the paper's future work): radius 32 to 44 mm, 5 trials each.
# Run it with:   proxexp run +experiment=object_radius
# The range is what the default hand can grasp at the paper's start: validation refuses 31 mm
# and 46 mm (no pose within the joint limits lets a fingertip touch the object there without
# a link inside it). Another hand moves those limits; validation decides, not this file, and
# refuses a radius outside them before any trial starts.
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
