"""Benchmark tasks that reproduce the paper in simulation."""
