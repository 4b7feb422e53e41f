# @package hydra.launcher
# Slurm through submitit, for a cluster (untested here: this machine has no cluster).
# Use it with:  proxexp run -m hydra/launcher=cluster modality=proximity,tactile,fiducial
# Every key is submitit's; the ones that matter most:
#   partition     Slurm partition to submit to (set it for your cluster)
#   timeout_min   wall-clock limit of one job (one run of `trials` trials) in minutes
#   cpus_per_task cores per job; a job runs its trials one after another on one core
#   mem_gb        memory per job; a trial needs well under 1 GB
#   array_parallelism  how many jobs of the sweep run at once
#   submitit_folder    where submitit keeps job scripts and logs (inside the sweep folder)
defaults:
  - submitit_slurm
partition: null
timeout_min: 60
cpus_per_task: 1
mem_gb: 2
nodes: 1
tasks_per_node: 1
array_parallelism: 64
submitit_folder: ${hydra.sweep.dir}/.submitit/%j
