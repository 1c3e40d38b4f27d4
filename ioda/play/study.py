"""Study mode: one participant through a protocol (practice, familiarization, conditions, questions).

``ioda-play +study=<protocol> participant=<n>`` runs participant ``n`` (an integer: it picks
the condition order) through the protocol ``ioda/conf/study/<protocol>.yaml``, the
paper's procedure:

1. **practice**: free control for up to ``practice.seconds`` (the paper: up to 3 minutes,
   every axis, an empty cup); ``return`` ends it early;
2. **familiarization**: replays of the rollouts ``familiarization.episodes`` of D (the
   paper: three carries); the states shown are saved as this participant's ``seen.npz``,
   and with ``familiarization.history: seen`` they are the D that IODA projects onto;
3. **conditions** in the participant's order (``order: permutation``: every order of the
   conditions in turn, the paper's full counterbalancing; ``latin_square``: a balanced
   Latin square), each followed by the Likert questions, answered in the window. With
   ``grow: true`` every trial the participant drives (whatever its condition) joins the D
   of their later trials ([GrowingStep][ioda.play.grow.GrowingStep]; the extend runs while
   they answer the questions), kept in ``driven.npz`` for a resume.

A protocol and the files read back (``study.json``, ``participant.json``) are bounded
before they are read (`PROTOCOL_LIMITS`, `STATE_LIMIT`); a larger or deeper one is
refused with an error naming the limit.

A study folder (``study.dir``) holds ``study.json`` (the protocol, checked against every
later participant) and one ``participant_<n>/`` each: ``participant.json`` (order,
progress, answers), ``practice.json``, ``seen.npz`` and one job folder per condition,
``<position>_<condition>/``, in the ``ioda-bench`` format with the answers as columns
``q_<id>``. A participant who quits resumes at the next unfinished step when run again.
``ioda-report <study.dir>`` draws the paper's Figs. 3, 4 and 6 from it.
"""

from __future__ import annotations

import itertools
import logging
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf, open_dict

from ioda.bench.growing import own_step
from ioda.core.controller import CONDITIONS
from ioda.core.errors import IODAError
from ioda.core.files import read_json
from ioda.core.history import History
from ioda.core.results import STUDY_JSON, job_problem
from ioda.core.validation import check_float, check_int, check_ints
from ioda.play.grow import GrowingStep
from ioda.play.live import Quit
from ioda.play.questions import Question, ask
from ioda.play.recording import append_episode, episode_row, job_config, save_json, save_live_files, write_job
from ioda.play.session import Session

log = logging.getLogger("ioda.play")
PARTICIPANT_JSON = "participant.json"
DRIVEN_NPZ = "driven.npz"
STATE_LIMIT = 2**20
"""The most bytes of ``study.json`` or ``participant.json`` read back (they hold a few KiB)."""
PROTOCOL_LIMITS = {"depth": 8, "nodes": 2000, "items": 50, "episodes": 200, "text": 5000}
"""Bounds of a protocol node, checked before it is converted: nesting depth below
``study``, config nodes in all, question items, familiarization episodes, characters of
any one string."""
DESIGNS = ("permutation", "latin_square")
TEXT = {
    "welcome": "Thank you for taking part. You will practise the controls, watch the robot do "
               "its task, then work with it a few times. After each time you answer two questions.",
    "practice": "Practice: get comfortable with the controls. You drive every axis yourself here. "
                "Press Return when you feel ready (or wait until the time is up).",
    "familiarization": "Now watch the robot do its task on its own. Nothing to press.",
    "task": "",
    "thanks": "That's all. Thank you!",
}


def latin_square(n: int) -> list[list[int]]:
    """A balanced Latin square (Williams design) of ``n`` conditions: ``n`` rows, ``2n`` when ``n`` is odd.

    Every condition takes every position equally often, and follows every other condition
    equally often.

    Example:
        >>> latin_square(4)
        [[0, 1, 3, 2], [1, 2, 0, 3], [2, 3, 1, 0], [3, 0, 2, 1]]
    """
    n = check_int("n (the number of conditions)", n, low=1)
    first, low, high = [0], 1, n - 1
    while len(first) < n:
        first.append(low)
        low += 1
        if len(first) < n:
            first.append(high)
            high -= 1
    rows = [[(c + r) % n for c in first] for r in range(n)]
    return rows + [row[::-1] for row in rows] if n % 2 else rows


def orders(conditions: list[str], design: str) -> list[list[str]]:
    """Every order of ``design`` (``permutation`` or ``latin_square``), as participants get them."""
    if design == "permutation":
        return [list(p) for p in itertools.permutations(conditions)]
    if design == "latin_square":
        return [[conditions[i] for i in row] for row in latin_square(len(conditions))]
    raise IODAError(f"study.order={design!r} is unknown; use one of {', '.join(DESIGNS)}")


def order_for(conditions: list[str], design: str, participant: int) -> list[str]:
    """Participant ``participant``'s order: order ``participant mod (number of orders)``."""
    every = orders(conditions, design)
    return every[participant % len(every)]


@dataclass(frozen=True)
class Protocol:
    """A study protocol (the ``study`` config node; see ``ioda/conf/study/paper_pour.yaml``)."""

    name: str
    dir: Path
    task: str
    conditions: list[str]
    order: str
    practice_seconds: float
    practice_axes: str
    practice_task: dict[str, Any]
    familiarization: list[int]
    history: str
    scale: int
    questions: list[Question]
    text: dict[str, str] = field(default_factory=dict)
    grow: bool = False

    @classmethod
    def from_cfg(cls, node: DictConfig) -> Protocol:
        """Check the protocol node and read it; every error names the key and what it accepts.

        The node's size is bounded first (`check_protocol_size`), then converted.
        """
        check_protocol_size(node)
        raw = OmegaConf.to_container(node, resolve=True)
        known = {"name", "dir", "task", "conditions", "order", "practice", "familiarization",
                 "questions", "text", "grow"}
        unknown = sorted(set(raw) - known)
        if unknown:
            raise IODAError(f"study has unknown keys {unknown}; accepted: {', '.join(sorted(known))}")
        conditions = list(raw.get("conditions") or [])
        bad = [c for c in conditions if c not in CONDITIONS]
        if not conditions or bad or len(set(conditions)) != len(conditions):
            raise IODAError(f"study.conditions={conditions} must list distinct conditions from "
                            f"{', '.join(CONDITIONS)}")
        practice = dict(raw.get("practice") or {})
        seconds = check_float("study.practice.seconds", practice.get("seconds", 0), low=0)
        familiar = dict(raw.get("familiarization") or {})
        episodes = list(check_ints("study.familiarization.episodes", familiar.get("episodes") or []))
        _check_count("study.familiarization.episodes", episodes, PROTOCOL_LIMITS["episodes"])
        history = familiar.get("history", "task")
        if history not in ("task", "seen"):
            raise IODAError(f"study.familiarization.history={history!r} is unknown; use 'task' (IODA "
                            "projects onto the task's D) or 'seen' (onto what the participant watched)")
        if history == "seen" and not episodes:
            raise IODAError("study.familiarization.history=seen needs familiarization episodes to watch")
        q = dict(raw.get("questions") or {})
        _check_count("study.questions.items", q.get("items") or [], PROTOCOL_LIMITS["items"])
        items = [Question(**item) for item in (q.get("items") or [])]
        if not items or len({i.id for i in items}) != len(items):
            raise IODAError(f"study.questions.items must hold questions with distinct ids, got "
                            f"{[i.id for i in items]}")
        text = {**TEXT, **dict(raw.get("text") or {})}
        unknown = sorted(set(text) - set(TEXT))
        if unknown:
            raise IODAError(f"study.text has unknown screens {unknown}; accepted: {', '.join(TEXT)}")
        orders(conditions, str(raw.get("order", "permutation")))  # checks the design
        grow = raw.get("grow", False)
        if not isinstance(grow, bool):
            raise IODAError(f"study.grow={grow!r} must be true or false")
        if grow and "ioda" not in conditions:
            raise IODAError(f"study.grow=true grows the D of the ioda condition, but "
                            f"study.conditions={conditions} has none")
        return cls(name=str(raw["name"]), dir=Path(str(raw.get("dir") or f"studies/{raw['name']}")),
                   task=str(raw.get("task")), conditions=conditions,
                   order=str(raw.get("order", "permutation")), practice_seconds=seconds,
                   practice_axes=str(practice.get("axes", "all")),
                   practice_task=dict(practice.get("task") or {}), familiarization=episodes,
                   history=history, scale=int(q.get("scale", 7)), questions=items, text=text,
                   grow=grow)

    def document(self) -> dict[str, Any]:
        """The protocol as written to ``study.json`` (``grow`` only when true, so the folders
        of studies that predate it stay joinable)."""
        document = {"name": self.name, "task": self.task, "conditions": self.conditions,
                "order": self.order, "practice": {"seconds": self.practice_seconds,
                                                  "axes": self.practice_axes, "task": self.practice_task},
                "familiarization": {"episodes": self.familiarization, "history": self.history},
                "questions": {"scale": self.scale, "items": [vars(q) for q in self.questions]},
                "text": self.text}
        return {**document, "grow": True} if self.grow else document


def _check_count(name: str, values, limit: int) -> None:
    if not isinstance(values, list | tuple):
        raise IODAError(f"{name} must be a list, got {type(values).__name__}")
    if len(values) > limit:
        raise IODAError(f"{name} holds {len(values)} entries; a protocol may hold at most {limit}")


def check_protocol_size(node: Any) -> None:
    """Refuse a protocol node nested deeper, or holding more nodes or longer strings, than
    `PROTOCOL_LIMITS`; walked without recursion and without resolving it.

    Raises:
        IODAError: naming the limit and where it was passed.
    """
    limits = PROTOCOL_LIMITS
    stack, seen = [(node, 0, "study")], 0
    while stack:
        item, depth, where = stack.pop()
        seen += 1
        if seen > limits["nodes"]:
            raise IODAError(f"the study protocol holds more than {limits['nodes']} config nodes; "
                            "a protocol is a few dozen")
        if depth > limits["depth"]:
            raise IODAError(f"the study protocol nests deeper than {limits['depth']} levels (at "
                            f"{where[:200]}); a protocol nests at most 4")
        if OmegaConf.is_dict(item):
            children = [(item._get_node(key), f"{where}.{key}") for key in item.keys()]
        elif OmegaConf.is_list(item):
            children = [(item._get_node(i), f"{where}[{i}]") for i in range(len(item))]
        else:
            value = item._value() if hasattr(item, "_value") else item
            if isinstance(value, str) and len(value) > limits["text"]:
                raise IODAError(f"{where[:200]} holds {len(value)} characters; a protocol's strings "
                                f"may hold at most {limits['text']}")
            continue
        stack.extend((child, depth + 1, name) for child, name in children)


def read_state(path: Path) -> Any:
    """A JSON file of the study folder (``study.json``, ``participant.json``), bounded by
    `STATE_LIMIT`; an error naming the file and the limit."""
    try:
        return read_json(path, limit=STATE_LIMIT)
    except (ValueError, OSError) as exc:
        raise IODAError(f"{path} cannot be read back ({exc}; at most {STATE_LIMIT} bytes, finite "
                        "numbers, a nesting Python can parse): is it the study folder's own file?") from exc


def participant_index(value: Any) -> int:
    """The participant id as an integer >= 0 (it picks the condition order)."""
    return check_int("participant (it picks the condition order)", value, low=0)


def join_study(protocol: Protocol, config: dict[str, Any]) -> Path:
    """Create the study folder with ``study.json``, or check that it holds this protocol."""
    path = protocol.dir / STUDY_JSON
    document = {"protocol": protocol.document(), "task_config": config.get("task"),
                "detector": config.get("detector"), "metric": config.get("metric"),
                "search": config.get("search"), "seed": config.get("seed")}
    if path.exists():
        held = read_state(path)
        if not isinstance(held, dict):
            raise IODAError(f"{path} is not a study's record (it holds a {type(held).__name__})")
        differ = sorted(k for k in document if held.get(k) != document[k])
        if differ:
            raise IODAError(f"{path} holds another protocol or setting (it differs in {differ}); a "
                            "participant joins only the study they belong to: use another study.dir")
        return path
    return save_json(path, {**document, "created": _now()})


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")


def run_participant(cfg: DictConfig) -> Path:
    """Run ``cfg.participant`` through ``cfg.study``; returns the participant's folder."""
    protocol = Protocol.from_cfg(cfg.study)
    p = participant_index(cfg.participant)
    if protocol.task != cfg.task.name:
        raise IODAError(f"study {protocol.name!r} is a protocol for task {protocol.task!r}, but the "
                        f"config chose task={cfg.task.name}")
    order = order_for(protocol.conditions, protocol.order, p)
    join_study(protocol, job_config(cfg))
    folder = protocol.dir / f"participant_{p}"
    state_path = folder / PARTICIPANT_JSON
    state = (read_state(state_path) if state_path.exists() else
             {"participant": p, "order": order, "design": protocol.order, "done": [],
              "answers": {}, "restarts": {}, "started": _now()})
    missing = ({"order", "done", "answers", "restarts"} - set(state) if isinstance(state, dict)
               else {"order"})
    if missing:
        raise IODAError(f"{state_path} is not a participant's record: it lacks {sorted(missing)}")
    if state["order"] != order:
        raise IODAError(f"{state_path} records the order {state['order']}, but the protocol now gives "
                        f"{order}; the protocol changed: use another study.dir")
    session = Session(cfg)
    try:
        _run(session, cfg, protocol, p, order, folder, state, state_path)
    except Quit:
        log.warning("participant %d stopped (done: %s); run the same command again to resume", p,
                    ", ".join(state["done"]) or "nothing")
    finally:
        save_json(state_path, state)
        session.close()
    return folder


def _run(session: Session, cfg: DictConfig, protocol: Protocol, p: int, order: list[str],
         folder: Path, state: dict[str, Any], state_path: Path) -> None:
    text = protocol.text
    if not state["done"]:
        session.message("welcome", "Welcome", text["welcome"])
    if protocol.practice_seconds and "practice" not in state["done"]:
        session.message("practice", "Practice", text["practice"])
        done = session.practice(protocol.practice_seconds, protocol.practice_axes,
                                protocol.practice_task, participant=p, lines=["Practice"])
        save_json(folder / "practice.json", done)
        state["done"].append("practice")
        save_json(state_path, state)
    seen_path = folder / "seen.npz"
    if protocol.familiarization and "familiarization" not in state["done"]:
        session.message("familiarization", "Watch the robot", text["familiarization"])
        parts = [session.replay(e, lines=[f"Watching {i + 1} of {len(protocol.familiarization)}"])
                 for i, e in enumerate(protocol.familiarization)]
        seen = History(*(np.concatenate([getattr(h, f) for h in parts])
                         for f in ("states", "episode_ids", "next_states", "actions")))
        seen.save(seen_path)
        state["done"].append("familiarization")
        save_json(state_path, state)
    history = History.load(seen_path) if protocol.history == "seen" else None
    grower = _grower(session, protocol, folder, history)
    instructions = text["task"] or session.view.instructions()
    for position, condition in enumerate(order, 1):
        job = folder / f"{position}_{condition}"
        if condition in state["done"] and job_problem(job) is None:
            continue
        title = f"Trial {position} of {len(order)}"
        session.message(f"trial-{position}", title, instructions)
        trial = session.trial(p)  # the same trial in every condition of a participant
        lines = [title] if session.painter.overlay == "participant" else [title, f"condition {condition}"]
        grown = {}
        if grower is not None:
            grower.ready()  # the last trial's extend, if it is still running
            grown = grower.columns()
        record, live = session.play(trial, condition, f"episode/{condition}", lines, history,
                                    step=grower.step if grower is not None else None)
        if grower is not None:
            grower.add(record)  # in the background, while the questions are answered
        answers, seconds = {}, {}
        for k, question in enumerate(protocol.questions):
            answers[question.id], seconds[question.id] = ask(
                session.window, question, protocol.scale, f"questions/{condition}/{question.id}",
                session.pacing.realtime, f"{title}: question {k + 1} of {len(protocol.questions)}")
        cfg_c = cfg.copy()
        with open_dict(cfg_c):
            cfg_c.condition = {"name": condition}
        extra = {"participant": p, "position": position, "order": ">".join(order),
                 **{f"q_{k}": v for k, v in answers.items()},
                 **{f"q_{k}_s": v for k, v in seconds.items()},
                 "restarts": live.restarts, **live.stats.columns(), **grown}
        step = None if condition != "ioda" else (grower.step if grower is not None
                                                 else session.step(history))
        row = episode_row(session.run, trial, record, episode=0, step=step, cfg=cfg_c, extra=extra)
        save_live_files(job, 0, live, session.video_fps)
        save_json(job / "answers.json", {"participant": p, "condition": condition, "position": position,
                                         "scale": protocol.scale, "answers": answers, "seconds": seconds})
        write_job(job, [row], cfg_c)
        if grower is not None and record.steps:
            append_episode(folder / DRIVEN_NPZ, record)  # for a resume: D grows by it again
        state["done"].append(condition)
        state["answers"][condition] = answers
        state["restarts"][condition] = live.restarts
        save_json(state_path, state)
    if grower is not None:
        grower.ready()
    session.message("thanks", "Thank you", text["thanks"], footer="press Return to close")
    state["finished"] = _now()


def _grower(session: Session, protocol: Protocol, folder: Path,
            history: History | None) -> GrowingStep | None:
    """The participant's growing step (``grow: true``): fitted on their D (the task's, or
    what they watched), grown by the trials they finished before a resume."""
    if not protocol.grow:
        return None
    grower = GrowingStep(own_step(session.run, history))
    driven = folder / DRIVEN_NPZ
    if driven.exists():
        grower.add_history(History.load(driven))
        log.info("D grown by the %d trials done before: %d states", grower.added,
                 len(grower.step.history))
    return grower
