"""ioda: partitioned control of learned robot policies with Imaginary Out-of-Distribution Actions."""

import ioda.tasks  # noqa: F401  (registers the built-in tasks' envs with gymnasium)
from ioda.core.base import Detector, Metric, Search
from ioda.core.build import build
from ioda.core.controller import CONDITIONS, Controller, EpisodePredicate, sb3_policy
from ioda.core.episode import Episode, User, run_episode
from ioda.core.errors import IODAError, NotFittedError
from ioda.core.expectation import UserExpectation
from ioda.core.history import History
from ioda.core.hookspecs import hookimpl
from ioda.core.partition import Partition
from ioda.core.plugins import create, get_plugin, registry
from ioda.core.step import IODA
from ioda.core.task import Task, TaskSetup, Trial
from ioda.core.wrapper import PartitionedControl

__version__ = "0.1.0"

__all__ = [
    "CONDITIONS",
    "IODA",
    "Controller",
    "Detector",
    "Episode",
    "EpisodePredicate",
    "History",
    "IODAError",
    "Metric",
    "NotFittedError",
    "Partition",
    "PartitionedControl",
    "Search",
    "Task",
    "TaskSetup",
    "Trial",
    "User",
    "UserExpectation",
    "build",
    "create",
    "get_plugin",
    "hookimpl",
    "registry",
    "run_episode",
    "sb3_policy",
]
