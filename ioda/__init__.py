"""ioda: partitioned control of learned robot policies with Imaginary Out-of-Distribution Actions."""

from ioda.core.base import Detector, Metric, Search
from ioda.core.build import build
from ioda.core.controller import CONDITIONS, Controller, sb3_policy
from ioda.core.history import History
from ioda.core.hookspecs import hookimpl
from ioda.core.partition import Partition
from ioda.core.plugins import create, get_plugin, registry
from ioda.core.step import IODA
from ioda.core.validation import IODAError, NotFittedError
from ioda.core.wrapper import PartitionedControl

__version__ = "0.1.0"

__all__ = [
    "CONDITIONS",
    "IODA",
    "Controller",
    "Detector",
    "History",
    "IODAError",
    "Metric",
    "NotFittedError",
    "Partition",
    "PartitionedControl",
    "Search",
    "build",
    "create",
    "get_plugin",
    "hookimpl",
    "registry",
    "sb3_policy",
]
