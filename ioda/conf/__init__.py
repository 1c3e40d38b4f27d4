"""Hydra configs of ioda-bench (a package so Hydra can find it by module name)."""
