# A SLURM cluster through Hydra's submitit launcher: one array job per sweep.
#   ioda-bench +experiment=paper_nav2d hydra/launcher=slurm hydra.launcher.partition=cpu
# Every field of submitit_slurm can be overridden; these are the ones ioda jobs care about.
# Run against a real controller by tests/test_slurm.py on the single-node cluster that
# tools/slurm/start.sh starts; docs/sweeps.md says how to point it at a real cluster.
defaults:
  - submitit_slurm

timeout_min: 120
cpus_per_task: 1        # ioda runs torch and faiss with one thread per job
mem_gb: 8
tasks_per_node: 1
array_parallelism: 64   # jobs of one sweep running at once
partition: null
