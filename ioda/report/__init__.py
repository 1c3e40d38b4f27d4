"""``ioda-report``: collect a sweep's results into one tidy table, statistics and plots."""
