# @package _global_
# The paper's Table I experiment (SPEC §7): proximity, tactile and fiducial, 10 trials each,
# in simulation. Run it with:   proxexp run +experiment=table1
# (it is a sweep by itself; the analysis lands in the sweep folder's analysis/ when it ends).
trials: 10
hydra:
  mode: MULTIRUN
  sweep:
    dir: results/sweeps/table1_${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      modality: proximity,tactile,fiducial
