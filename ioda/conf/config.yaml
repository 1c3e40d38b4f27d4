# ioda-bench: compose task x condition x detector x metric x search x user.
# detector/metric/search options come from the registered plugins' own defaults; each
# task brings its own config node, its users (the `user` group) and its presets.
defaults:
  - bench_options     # the typed schema of the options below (ioda.bench.configs.BenchOptions)
  - task: nav2d
  - condition: ioda
  - calibration: quantile
  - detector: deep_svdd
  - metric: l1
  - search: kdtree
  - _self_

seed: 0
episodes: 10
progress: true
cache_dir: .ioda_cache   # fitted detectors/metrics/indexes shared by jobs; null disables
resume: false     # skip the job when its output dir already holds complete results of this config
monitor: false    # under rl: run the configured detector beside the policy and record its flags (lead time)
grow: false       # each episode the user drives joins D for the next (IODA.extend)
vector_envs: 1    # run the episodes this many at a time in a gymnasium vector env

hydra:
  help:
    app_name: ioda-bench
    header: |
      ioda-bench: run one task under one condition (rl, stop, ioda) with an OOD detector, a
      distance metric and a projection search; -m sweeps any of them (a,b,c or glob(*)).
    template: |
      ${hydra.help.header}
      Usage: ioda-bench [-m] [group=option ...] [key=value ...]
        ioda-bench task=pour condition=ioda detector=knn episodes=20
        ioda-bench -m condition=rl,stop,ioda 'seed=range(3)' hydra/launcher=joblib
        ioda-bench +experiment=paper_nav2d          (a preset; see the experiment group)

      == The app's own options ==
        episodes=N        episodes (trials) per job (default 10)
        seed=N            seeds every episode: episode i uses the generator (seed, i)
        cache_dir=PATH    fitted detectors, metrics and indexes shared between jobs
                          (default .ioda_cache; null disables)
        resume=true       skip a job whose output folder holds complete results of this config
        progress=false    no progress bar
        outputs           a run writes into hydra.run.dir (outputs/<task>/<time>), a sweep into
                          hydra.sweep.dir/<job number> (multirun/<time>/N): results.csv, one
                          row per episode; trajectories.npz; summary.json, written last. A job
                          that fails in a sweep writes error.json and the sweep goes on; then
                          ioda-bench exits 1 and lists the failed jobs. ioda-report DIR
                          collects a run or sweep into tables, tests and plots.

      == Config groups (group=option) ==
      ${ioda_groups:}
      Each task brings its own users (user=...) and presets (+experiment=...); a plugin's
      options are its constructor's keyword arguments (detector.quantile=0.95); a task's
      are the keys of its task.yaml, typed by their defaults (task.max_steps=100: every
      task takes max_steps; a key a task lacks fails that task's jobs). --config-dir DIR
      adds DIR's own experiment/ presets.

      == This run's config (--cfg job prints it resolved) ==
      $CONFIG
      ${hydra.help.footer}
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
