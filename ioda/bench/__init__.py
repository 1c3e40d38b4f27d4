"""The ``ioda-bench`` Hydra app: run a task under one condition and write its results."""
