# ioda-bench: compose task x condition x detector x metric x search x user.
# detector/metric/search options come from the registered plugins' own defaults; each
# task brings its own config node, its users (the `user` group) and its presets.
defaults:
  - task: nav2d
  - condition: ioda
  - detector: deep_svdd
  - metric: l1
  - search: kdtree
  - _self_

seed: 0
episodes: 10
progress: true
cache_dir: .ioda_cache   # fitted detectors/metrics/indexes shared by jobs; null disables
resume: false     # skip the job when its output dir already holds complete results of this config

hydra:
  callbacks:
    job_progress:
      _target_: ioda.bench.callbacks.JobProgress
    sweep_failures:
      _target_: ioda.bench.callbacks.SweepFailures
  job:
    chdir: false
  run:
    dir: outputs/${task.name}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
