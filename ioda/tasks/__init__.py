"""The built-in benchmark tasks; importing this registers their envs with gymnasium."""

from ioda.tasks import lander, nav2d, pour  # noqa: F401  (each registers its env id on import)
