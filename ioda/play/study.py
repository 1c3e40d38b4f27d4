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
   Latin square), each followed by the Likert questions, answered in the window.

A study folder (``study.dir``) holds ``study.json`` (the protocol, checked against every
later participant) and one ``participant_<n>/`` each: ``participant.json`` (order,
progress, answers), ``practice.json``, ``seen.npz`` and one job folder per condition,
``<position>_<condition>/``, in the ``ioda-bench`` format with the answers as columns
``q_<id>``. A participant who quits resumes at the next unfinished step when run again.
``ioda-report <study.dir>`` draws the paper's Figs. 3, 4 and 6 from it.
"""

from __future__ import annotations

import itertools
import json
import logging
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf, open_dict

from ioda.core.controller import CONDITIONS
from ioda.core.errors import IODAError
from ioda.core.history import History
from ioda.core.results import STUDY_JSON, job_problem
from ioda.core.validation import check_float, check_int, check_ints
from ioda.play.live import Quit
from ioda.play.questions import Question, ask
from ioda.play.recording import episode_row, job_config, save_json, save_live_files, write_job
from ioda.play.session import Session

log = logging.getLogger("ioda.play")
PARTICIPANT_JSON = "participant.json"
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

    @classmethod
    def from_cfg(cls, node: DictConfig) -> Protocol:
        """Check the protocol node and read it; every error names the key and what it accepts."""
        raw = OmegaConf.to_container(node, resolve=True)
        known = {"name", "dir", "task", "conditions", "order", "practice", "familiarization",
                 "questions", "text"}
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
        history = familiar.get("history", "task")
        if history not in ("task", "seen"):
            raise IODAError(f"study.familiarization.history={history!r} is unknown; use 'task' (IODA "
                            "projects onto the task's D) or 'seen' (onto what the participant watched)")
        if history == "seen" and not episodes:
            raise IODAError("study.familiarization.history=seen needs familiarization episodes to watch")
        q = dict(raw.get("questions") or {})
        items = [Question(**item) for item in (q.get("items") or [])]
        if not items or len({i.id for i in items}) != len(items):
            raise IODAError(f"study.questions.items must hold questions with distinct ids, got "
                            f"{[i.id for i in items]}")
        text = {**TEXT, **dict(raw.get("text") or {})}
        unknown = sorted(set(text) - set(TEXT))
        if unknown:
            raise IODAError(f"study.text has unknown screens {unknown}; accepted: {', '.join(TEXT)}")
        orders(conditions, str(raw.get("order", "permutation")))  # checks the design
        return cls(name=str(raw["name"]), dir=Path(str(raw.get("dir") or f"studies/{raw['name']}")),
                   task=str(raw.get("task")), conditions=conditions,
                   order=str(raw.get("order", "permutation")), practice_seconds=seconds,
                   practice_axes=str(practice.get("axes", "all")),
                   practice_task=dict(practice.get("task") or {}), familiarization=episodes,
                   history=history, scale=int(q.get("scale", 7)), questions=items, text=text)

    def document(self) -> dict[str, Any]:
        """The protocol as written to ``study.json``."""
        return {"name": self.name, "task": self.task, "conditions": self.conditions,
                "order": self.order, "practice": {"seconds": self.practice_seconds,
                                                  "axes": self.practice_axes, "task": self.practice_task},
                "familiarization": {"episodes": self.familiarization, "history": self.history},
                "questions": {"scale": self.scale, "items": [vars(q) for q in self.questions]},
                "text": self.text}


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
        held = json.loads(path.read_text())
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
    state = (json.loads(state_path.read_text()) if state_path.exists() else
             {"participant": p, "order": order, "design": protocol.order, "done": [],
              "answers": {}, "restarts": {}, "started": _now()})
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
    instructions = text["task"] or session.view.instructions()
    for position, condition in enumerate(order, 1):
        job = folder / f"{position}_{condition}"
        if condition in state["done"] and job_problem(job) is None:
            continue
        title = f"Trial {position} of {len(order)}"
        session.message(f"trial-{position}", title, instructions)
        trial = session.trial(p)  # the same trial in every condition of a participant
        lines = [title] if session.painter.overlay == "participant" else [title, f"condition {condition}"]
        record, live = session.play(trial, condition, f"episode/{condition}", lines, history)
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
                 "restarts": live.restarts, **live.stats.columns()}
        step = session.step(history) if condition == "ioda" else None
        row = episode_row(session.run, trial, record, episode=0, step=step, cfg=cfg_c, extra=extra)
        save_live_files(job, 0, live, session.video_fps)
        save_json(job / "answers.json", {"participant": p, "condition": condition, "position": position,
                                         "scale": protocol.scale, "answers": answers, "seconds": seconds})
        write_job(job, [row], cfg_c)
        state["done"].append(condition)
        state["answers"][condition] = answers
        state["restarts"][condition] = live.restarts
        save_json(state_path, state)
    session.message("thanks", "Thank you", text["thanks"], footer="press Return to close")
    state["finished"] = _now()
