"""Exercises that check the student: ``pco.exercises.check("06.1", answer, ...)``.

Every exercise of the course has a work cell that names its answer (``answer = ...``, the
Ellipsis standing for "not answered yet") and, after it, a visible check cell. The check

* says "not answered yet" while ``answer`` is still ``...``, so that Run All goes on;
* raises :class:`WrongAnswer` (an ``AssertionError``) with a hint on a wrong answer;
* says why the answer is right when it is, and compares a "predict first" question's recorded
  ``prediction`` with what the answer shows.

A check never reads the worked solution: it computes what is right from the inputs the cell
passes it (the notebook's own runs, tables or scans), so that it judges any answer. The hidden
solution cell ends with ``assert pco.exercises.check(...)``, which nbval runs on every notebook.
Each notebook's exercises live in the module named after its topic; this face holds the
registry and the check.
"""

from __future__ import annotations

import importlib
import math
from dataclasses import dataclass
from typing import Any, Callable

#: the answer of a work cell nobody has filled in (``answer = ...``)
MISSING = Ellipsis

#: the modules that register exercises, in the course's order (00-index ... 09-learning-curve)
TOPICS = ("index", "data_conversion", "encodings", "models", "training", "evaluation",
          "ablations", "learned_prior", "robustness", "learning_curve")


class WrongAnswer(AssertionError):
    """An answer the check can show to be wrong; the message names the exercise and a hint."""


@dataclass(frozen=True)
class Exercise:
    """One exercise: ``judge(answer, **inputs)`` returns None when the answer is right and a hint
    (what is off, where to look) when it is not; ``why(answer, **inputs)`` says why the right
    answer is right; ``predicted(answer, **inputs)``, for a "predict first" question, gives the
    value the student's ``prediction`` is compared with."""

    key: str
    title: str
    judge: Callable[..., str | None]
    why: Callable[..., str]
    predicted: Callable[..., Any] | None = None


@dataclass(frozen=True)
class Verdict:
    """What a check found: ``status`` is "right" or "missing" (a wrong answer raises); true only
    when right, so that a solution cell can ``assert`` it."""

    key: str
    status: str
    message: str

    def __bool__(self) -> bool:
        return self.status == "right"

    def __repr__(self) -> str:
        return self.message

    def _repr_markdown_(self) -> str:
        return self.message


REGISTRY: dict[str, Exercise] = {}


def exercise(key: str, title: str, *, why: Callable[..., str] | str,
             predicted: Callable[..., Any] | None = None):
    """Register the decorated judge as exercise ``key`` ("NN.k": notebook NN, exercise k)."""
    def register(judge: Callable[..., str | None]) -> Callable[..., str | None]:
        if key in REGISTRY:
            raise ValueError(f"exercise {key} is registered twice")
        explain = why if callable(why) else (lambda answer, **inputs: why)
        REGISTRY[key] = Exercise(key, title, judge, explain, predicted)
        return judge
    return register


def load() -> dict[str, Exercise]:
    """Every exercise of the course (importing each topic's module registers its own)."""
    for topic in TOPICS:
        importlib.import_module(f"{__name__}.{topic}")
    return REGISTRY


def check(key: str, answer: Any = MISSING, *, prediction: Any = MISSING, **inputs) -> Verdict:
    """Judge ``answer`` to exercise ``key`` on the notebook's ``inputs``; see the module's doc."""
    exercises = load()
    if key not in exercises:
        raise KeyError(f"no exercise {key!r}; the course has {', '.join(sorted(exercises))}")
    ex = exercises[key]
    head = f"Exercise {key} ({ex.title})"
    if answer is MISSING:
        return _say(Verdict(key, "missing", f"{head}: not answered yet. Set `answer = ...` in the "
                                            "cell above to your result and run this cell again."))
    hint = ex.judge(answer, **inputs)
    if hint:
        raise WrongAnswer(f"{head}: not right yet. {hint}")
    message = f"{head}: right. {ex.why(answer, **inputs)}"
    if ex.predicted is not None:
        truth = ex.predicted(answer, **inputs)
        if prediction is MISSING:
            message += f" (No prediction was recorded; the answer is {_plain(truth)}.)"
        else:
            verdict = "as you predicted" if _same(prediction, truth) else "not what you predicted"
            message += f" You predicted {_plain(prediction)}; the answer is {_plain(truth)}: {verdict}."
    return _say(Verdict(key, "right", message))


def number(value) -> float | None:
    """``value`` as a finite float, or None (a judge's hint then says what it got)."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def close(a: float, b: float, rel: float = 1e-3) -> bool:
    """``a`` within ``rel`` of ``b``, relative to ``b``."""
    return abs(a - b) <= rel * abs(b)


def dict_hint(answer: Any, keys: tuple[str, ...], form: str) -> str | None:
    """None when ``answer`` is a dict holding ``keys``, else a hint naming the ``form`` asked
    and what was given."""
    if isinstance(answer, dict) and set(keys) <= set(answer):
        return None
    return (f"answer is a dict {form}, got {type(answer).__name__}"
            + (f" with keys {sorted(answer)}" if isinstance(answer, dict) else ""))


def _same(prediction: Any, truth: Any) -> bool:
    if isinstance(prediction, str) and isinstance(truth, str):
        return prediction.strip().lower() == truth.strip().lower()
    return bool(prediction == truth)


def _plain(value: Any) -> str:
    return {True: "yes", False: "no"}.get(value, str(value)) if isinstance(value, bool) else str(value)


def _say(verdict: Verdict) -> Verdict:
    # shown as the check cell's output (its repr), so that Run All prints each check once
    return verdict


__all__ = ["MISSING", "REGISTRY", "Exercise", "Verdict", "WrongAnswer", "check", "close", "dict_hint",
           "exercise", "load", "number"]
