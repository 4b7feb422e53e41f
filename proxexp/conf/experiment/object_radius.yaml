# @package _global_
# Objects of other sizes (the paper's future work): radius 30 to 45 mm, 5 trials each.
# Run it with:   proxexp run +experiment=object_radius
trials: 5
hydra:
  mode: MULTIRUN
  sweep:
    dir: results/sweeps/object_radius_${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}_${modality.name}_r${task.object_radius_mm}
  sweeper:
    params:
      modality: proximity,tactile,fiducial
      task.object_radius_mm: 30,35,40,45
