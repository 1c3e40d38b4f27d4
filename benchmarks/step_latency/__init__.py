"""The parts of `benchmarks/latency.py`, one concern each.

- `data`: the histories (smooth goal-directed rollouts, random walks) and the query
  states (just past a detector's boundary, at set distances, walks out of D).
- `timing`: percentiles of single calls and throughput of batches, on one thread.
- `reference`: the paper's per-step algorithm, timed beside ioda in the same run.
- `grid`: every detector x search at each |D| and d (the default mode).
- `gaps`: each search's projection alone at set distances from D (`--gaps`).
- `walks`: the whole step along walks out of D, in control-loop order (`--walks`).
- `targets`: the issue's targets at |D| = 1e6, measured and set beside them (`--targets`).
- `report`: tables, CSV, the preamble and the docs' Performance page.
"""
