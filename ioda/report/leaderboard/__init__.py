"""A leaderboard of detectors: ranked by a task's score rescaled within each setting and policy.

Built from collected results (one row per episode, or one per run) of IODA runs that
differ in their detector. A *run* is one job (a detector in one setting with one policy
seed); a *setting* is one value of the task's ``settings`` (nav2d's variant and level,
and the user where a sweep varies it). Following Agarwal et al. (2021):

- [entries][ioda.report.leaderboard.entries]: each run's score rescaled within its
  setting and policy seed (the worst detector's run on that policy 0, the best one's 1),
  a detector's **score** the mean over
  settings, each weighing the same, with a stratified-bootstrap 95% CI; beside it the
  IQM of the raw runs, the mean with a CI across policy seeds, the detection numbers of
  [ioda.core.detection][], the intervention cost and the IODA step's cost;
- [document][ioda.report.leaderboard.document]: all of it as JSON, with the pairs
  whose CIs do not overlap, every pair's paired difference ([ioda.stats.paired][]) and
  the probability of improvement between every pair;
- [markdown][ioda.report.leaderboard.markdown]: the page, rendered from the JSON alone;
- [plots][ioda.report.leaderboard.plots]: performance profiles and the probabilities
  of improvement;
- [cli][ioda.report.leaderboard.cli]: ``python -m ioda.report.leaderboard RESULTS.csv
  --out DIR`` writes ``DIR/leaderboard.md``, ``DIR/leaderboard.json`` and ``DIR/img/``;
- [across][ioda.report.leaderboard.across]: one leaderboard over several tasks, each
  rescaled on its own and weighing the same (``python -m ioda.report.leaderboard.across``).

``ioda-report`` puts the same leaderboard in its report ([section][ioda.report.leaderboard.page.section]).
"""

from ioda.report.leaderboard.document import read_document, to_document, write_document
from ioda.report.leaderboard.entries import REPLICATE, Entry, Ranking, rank, runs_of
from ioda.report.leaderboard.markdown import render
from ioda.report.leaderboard.page import leaderboard, page, section

__all__ = ["REPLICATE", "Entry", "Ranking", "leaderboard", "page", "rank", "read_document",
           "render", "runs_of", "section", "to_document", "write_document"]
