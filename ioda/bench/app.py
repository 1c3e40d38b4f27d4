"""``ioda-bench``: one task under one condition, detector, metric, search and user.

Example:

    ioda-bench task=nav2d condition=ioda detector=deep_svdd metric=l1 search=kdtree
    ioda-bench -m condition=rl,stop,ioda task.variant=leave_penalty,return
"""

from __future__ import annotations

import logging
import sys
import traceback
from collections.abc import Callable
from contextlib import ExitStack, contextmanager, suppress
from pathlib import Path
from typing import Any

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig

from ioda.bench.configs import (
    BENCH_GROUPS,
    check_options,
    misspelt_keys,
    register_help_resolver,
    register_plugin_configs,
)
from ioda.bench.help import app_help, wants_help
from ioda.bench.run import Run, config_columns, format_summary, job_config
from ioda.core.errors import IODAError
from ioda.core.files import folder_lock
from ioda.core.results import ERROR_JSON, read_complete, write_error

log = logging.getLogger("ioda.bench")


def run(cfg: DictConfig, out_dir: str | Path) -> dict[str, Any]:
    """Run ``cfg.episodes`` episodes and write results into ``out_dir``; returns the summary.

    The job is a [Run][ioda.bench.run.Run]'s [execute][ioda.bench.run.Run.execute]. With
    ``resume=true``, a complete earlier run of the same config in ``out_dir`` is returned
    without running again.
    """
    check_options(cfg)
    if cfg.resume and (done := read_complete(out_dir, job_config(cfg))) is not None:
        log.info("resume: %s already holds complete results; skipped", out_dir)
        return done
    return Run(cfg).execute(out_dir)


class JobRefused(IODAError):
    """A job [guarded][ioda.bench.app.guarded] refused before it ran; the message says why."""


REFUSED_SUFFIX = ".refused"


def refusal_folder(out_dir: str | Path) -> Path:
    """Where a sweep records a refused job: beside its folder, never inside it.

    The job's own folder is another writer's, a complete job of another config, or a
    symlink leading elsewhere; ``<folder>.refused/error.json`` is in the sweep folder, so
    the job is listed as failed like any other (and by ``ioda-report``).
    """
    folder = Path(out_dir)
    return folder.with_name(folder.name + REFUSED_SUFFIX)


@contextmanager
def guarded(cfg: DictConfig, out_dir: str | Path):
    """Hold a job folder's lock while the block runs, after refusing what must not be written.

    Taken by the process that launches a job (the sweep's, not the forked child), so a
    refusal is raised out of the job, never recorded inside a folder another writer
    holds: a job folder that is a symlink (a received sweep folder leading elsewhere),
    one that another live process writes (`ioda.core.files.folder_lock`
    names it), or, with ``resume=true``, one that holds a complete job of another config
    ([read_complete][ioda.core.results.read_complete] names where they differ). Each
    refusal is a [JobRefused][ioda.bench.app.JobRefused]; once the job may run, the record
    of an earlier refusal ([refusal_folder][ioda.bench.app.refusal_folder]) is removed.
    """
    folder = Path(out_dir)
    if folder.is_symlink():
        raise JobRefused(f"the job folder {str(folder)!r} is a symlink to {str(folder.resolve())!r}; "
                         "refused: results are written only into real folders")
    with ExitStack() as held:
        try:
            held.enter_context(folder_lock(folder))
            if cfg.resume:
                read_complete(folder, job_config(cfg))  # raises on a complete job of another config
        except JobRefused:
            raise
        except IODAError as exc:
            raise JobRefused(str(exc)) from exc
        _clear_refusal(folder)
        yield


def _clear_refusal(folder: Path) -> None:
    refused = refusal_folder(folder)
    if refused.is_dir() and not refused.is_symlink():
        (refused / ERROR_JSON).unlink(missing_ok=True)
        with suppress(OSError):  # not empty: something else is in it, left alone
            refused.rmdir()


def _record_refusal(cfg: DictConfig, out_dir: str, exc: JobRefused) -> None:
    """In a sweep: record a refused job as failed, beside its folder, and go on."""
    from ioda.bench.callbacks import SweepFailures

    log.error("job in %s refused: %s", out_dir, exc)
    refused = refusal_folder(out_dir)
    if refused.is_symlink():  # a received sweep folder's trap: listed, not written through
        SweepFailures.failed.append(f"{Path(out_dir).name}: JobRefused: {exc} "
                                    f"(not recorded: {str(refused)!r} is a symlink)")
        return
    refused.mkdir(parents=True, exist_ok=True)
    write_error(refused, config_columns(cfg), exc, "")


def _job(cfg: DictConfig, out_dir: str, sweep: bool) -> None:
    """Run one job; in a sweep, a failing job records its error and lets the others run."""
    try:
        summary = run(cfg, out_dir)
    except Exception as exc:
        if not sweep:
            raise
        write_error(out_dir, config_columns(cfg), exc, traceback.format_exc())
        log.error("job in %s failed: %s: %s", out_dir, type(exc).__name__, exc)
        return
    print(format_summary(summary))
    print(f"results in {out_dir}")


def _isolated_job(cfg: DictConfig, out_dir: str) -> None:
    """A sweep job in a child process, so a native crash (a C++ abort) fails only this job.

    The child records Python errors itself; when it dies by a signal or exits without a
    record, the parent writes ``error.json`` naming how it died, and the sweep goes on.
    The child is forked from a parent that has imported what earlier jobs imported (see
    [in_child][ioda.bench.app.in_child]), so a job pays for torch, the physics and the
    plugins' libraries only once per sweep process, not once per job.
    """
    import signal

    code = in_child(_job, cfg, out_dir, True)  # the caller holds the folder's lock
    if code == 0 or (Path(out_dir) / ERROR_JSON).exists():
        return
    how = (f"signal {signal.Signals(-code).name}" if code < 0 else f"exit code {code}")
    crash = RuntimeError(f"the job's process died ({how}): a native crash, e.g. an assertion "
                         "in a C or C++ library")
    write_error(out_dir, config_columns(cfg), crash, "")
    log.error("job in %s crashed: %s", out_dir, how)


PRELOAD = ("torch",)
"""Imported by a sweep's process before its first job: every run needs them (a
[Run][ioda.bench.run.Run] sets torch's threads)."""


def in_child(target: Callable[..., Any], *args: Any) -> int:
    """Run ``target(*args)`` in a forked child process; its exit code (``-N``: killed by signal N).

    The parent imports `PRELOAD` first, and afterwards every module the child imported,
    in the child's order, so the next child starts with them loaded. Which modules a job
    needs (the task's physics, a detector's library) is learnt from the jobs, never named
    here. A module that does not import in the parent is skipped; the next child imports
    it itself. The child's numbers do not change: it runs the same code on the same
    modules, only loaded earlier.
    """
    import multiprocessing
    import os

    _import_all(PRELOAD)
    context = multiprocessing.get_context("fork")
    receive, send = context.Pipe(duplex=False)
    child = context.Process(target=_report_imports, args=(send, os.getpid(), target, *args))
    child.start()
    send.close()  # the child holds the only writer: its end (or death) ends the read
    try:
        imported = receive.recv()
    except Exception:  # noqa: BLE001 - died before reporting (a native crash): nothing learnt
        imported = []
    finally:
        receive.close()
    child.join()
    _import_all(imported)
    return child.exitcode


def _report_imports(send, parent: int, target: Callable[..., Any], *args: Any) -> None:
    """In the child: run ``target(*args)``, then send the parent the modules it imported.

    The child first asks Linux to kill it when its parent dies (``PR_SET_PDEATHSIG``),
    then checks that the parent is still there, so a SIGKILL of the sweep's process
    leaves no job running on its own.
    """
    _die_with_parent(parent)
    before = set(sys.modules)
    try:
        target(*args)
    finally:
        send.send([name for name in list(sys.modules) if name not in before])
        send.close()


PR_SET_PDEATHSIG = 1


def _die_with_parent(parent: int) -> None:
    """Have this process killed when ``parent`` dies (Linux); exit now if it already has."""
    import ctypes
    import os
    import signal

    if sys.platform.startswith("linux"):
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) != 0:
            log.warning("prctl(PR_SET_PDEATHSIG) failed (errno %d): a job may outlive its sweep",
                        ctypes.get_errno())
    if os.getppid() != parent:  # the parent died before the request took effect
        os._exit(1)


def _import_all(names) -> None:
    import importlib

    for name in names:
        if name in sys.modules or name.startswith("__"):
            continue
        try:
            importlib.import_module(name)
        except Exception as exc:  # noqa: BLE001 - not importable by name (made at run time)
            log.debug("not preloaded: %s (%s: %s)", name, type(exc).__name__, exc)


@hydra.main(version_base="1.3", config_path="../conf", config_name="config")
def _main(cfg: DictConfig) -> None:
    hydra_cfg = HydraConfig.get()
    out_dir = hydra_cfg.runtime.output_dir
    if hydra_cfg.mode != RunMode.MULTIRUN:
        with guarded(cfg, out_dir):
            _job(cfg, out_dir, sweep=False)
        return
    try:
        with guarded(cfg, out_dir):
            _isolated_job(cfg, out_dir)
    except JobRefused as exc:  # one refused job of a sweep fails alone, like a failing job
        _record_refusal(cfg, out_dir, exc)


def main() -> None:
    """Console entry point: register plugin configs, hand over to Hydra, exit 1 if a sweep job failed."""
    register_plugin_configs()
    register_help_resolver(BENCH_GROUPS)
    if wants_help(sys.argv[1:]):
        print(app_help("config", sys.argv[1:]))
        return
    from ioda.bench.callbacks import SweepFailures

    SweepFailures.failed.clear()
    for hint in misspelt_keys([a for a in sys.argv[1:] if not a.startswith("-")]):
        print(f"ioda-bench: {hint}", file=sys.stderr)
    _main()
    if SweepFailures.failed:
        sys.exit(1)


if __name__ == "__main__":
    main()
