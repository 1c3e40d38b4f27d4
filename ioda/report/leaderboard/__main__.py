"""``python -m ioda.report.leaderboard``."""

from ioda.report.leaderboard.cli import main

raise SystemExit(main())
