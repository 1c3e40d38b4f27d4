# @package _global_
# The paper's user study (Figs. 4-6) in simulation, on the paper's configuration (Deep SVDD +
# L1 over the whole state): rl / stop / ioda x the two simulated users x the three carry
# policies (training seeds), 20 trials each (20 user seeds: trial i draws its noise and its
# tip from the generator (seed, i)). 18 jobs, 360 trials.
#   ioda-bench +experiment=paper_pour hydra/launcher=joblib hydra.launcher.n_jobs=2 hydra.sweep.dir=outputs/paper_pour
#   ioda-report outputs/paper_pour
defaults:
  - override /task: pour
  - override /detector: deep_svdd
  - override /metric: l1
  - override /search: kdtree

episodes: 20

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      condition: rl,stop,ioda
      user: expectation,reactive
      task.policy_seed: 0,1,2
