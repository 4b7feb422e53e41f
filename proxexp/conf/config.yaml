# The primary config: one simulated run of the paper's task. Every group's options live in
# the folder of the same name; schemas (dataclasses) are registered by proxexp.config.
defaults:
  - proxexp_schema
  # First, so that an object or a hand may name its own controller (object/box.yaml: the
  # gait; hand/opposed.yaml: MPPI, which wins, being later). The command line still picks.
  - controller: mppi
  - backend: sim
  - task: paper
  - object: cylinder
  - hand: opposed
  - modality: proximity
  - filter: pf
  - dynamics: quasistatic
  # A controller's settings that depend on the hand it drives: hand_controller/HAND_CONTROLLER
  # when that file exists (Hydra's "specializing configuration" pattern); the command line
  # still overrides them.
  - optional hand_controller: ${hand}_${controller}
  # Sweeps use every core of this machine; see hydra/launcher/ for a Slurm cluster.
  - override hydra/launcher: joblib
  # Hydra's basic sweeper, but it does not compose again the jobs `proxexp run` checked.
  - override hydra/sweeper: proxexp
  # The terminal and the run folder's log file show the same lines (proxexp/logs.py).
  - override hydra/job_logging: proxexp
  - _self_

trials: 10
seed: 0

hydra:
  run:
    dir: results/${now:%Y-%m-%d}/${now:%H-%M-%S}_${modality.name}
  sweep:
    dir: results/sweeps/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}_${modality.name}
  job:
    # Names the log file (proxexp.log) and the Slurm job; Hydra would take the module's (cli).
    name: proxexp
    chdir: false
  callbacks:
    # When a sweep ends, its folder gets jobs.csv and analysis/ (tables, statistics, figures).
    analyze:
      _target_: proxexp.analysis.callback.AnalyzeOnMultirunEnd
