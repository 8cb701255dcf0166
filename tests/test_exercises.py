"""Every exercise checks the student: for each one, on hand-made inputs, the worked answer passes
its check, two wrong answers (one a plausible mistake) fail it with a hint, and a missing answer
says "not answered yet". The notebooks' own cells are checked too: every exercise has a work cell
naming its answer, a visible check and a solution cell that asserts the check (which nbval runs
on the tiny profile)."""

from __future__ import annotations

import importlib
import json
import re
from pathlib import Path

import pytest

from pco import exercises

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("[0-9][0-9]-*.ipynb"))
#: each notebook's cases live in tests/exercises_NN.py as CASES = {"NN.k": ExerciseCase(...)}
CASES = {key: case for nb in NOTEBOOKS
         for key, case in importlib.import_module(f"exercises_{nb.name[:2]}").CASES.items()}
KEYS = sorted(exercises.load())


def cells(nb: Path) -> list[dict]:
    return [{"type": c["cell_type"], "source": "".join(c["source"]),
             "solution": "solution" in c.get("metadata", {}).get("tags", [])}
            for c in json.loads(nb.read_text())["cells"]]


def test_every_exercise_has_its_cases_and_its_cells():
    assert KEYS and sorted(CASES) == KEYS, "one set of cases per registered exercise"
    for nb in NOTEBOOKS:
        cs = cells(nb)
        titles = [c for c in cs if c["type"] == "markdown" and c["source"].startswith("### Exercise")]
        keys = [k for k in KEYS if k.startswith(nb.name[:2] + ".")]
        assert len(titles) == len(keys), f"{nb.name}: {len(titles)} exercises, checks for {keys}"
        for key in keys:
            call = f'pco.exercises.check("{key}"'
            checks = [i for i, c in enumerate(cs) if c["type"] == "code" and not c["solution"]
                      and c["source"].lstrip().startswith(call)]
            assert len(checks) == 1, f"{nb.name}: one visible check cell for {key}"
            work = cs[checks[0] - 1]
            assert work["type"] == "code" and re.search(r"^answer = \.\.\.", work["source"], re.M), \
                f"{nb.name}: the cell before {key}'s check names its answer (answer = ...)"
            assert any(c["solution"] and f"assert {call}" in c["source"] for c in cs), \
                f"{nb.name}: {key}'s solution asserts its check"


@pytest.mark.parametrize("key", KEYS)
def test_the_worked_answer_passes(key):
    case = CASES[key]
    inputs = case.inputs()
    kwargs = {} if case.prediction is None else {"prediction": case.prediction(inputs)}
    verdict = exercises.check(key, case.right(inputs), **kwargs, **inputs)
    assert verdict and verdict.status == "right", verdict
    assert "as you predicted" in verdict.message or case.prediction is None, verdict


@pytest.mark.parametrize("key", KEYS)
def test_two_wrong_answers_fail_with_a_hint(key):
    case = CASES[key]
    inputs = case.inputs()
    for wrong in case.wrong:
        with pytest.raises(exercises.WrongAnswer, match=rf"Exercise {re.escape(key)} .*not right yet\. \w"):
            exercises.check(key, wrong(inputs), **inputs)


@pytest.mark.parametrize("key", KEYS)
def test_a_missing_answer_says_so(key):
    verdict = exercises.check(key, ..., **CASES[key].inputs())
    assert not verdict and "not answered yet" in verdict.message


def test_a_wrong_prediction_is_named_but_not_failed():
    key = next(k for k in KEYS if exercises.REGISTRY[k].predicted is not None)
    case = CASES[key]
    inputs = case.inputs()
    truth = exercises.REGISTRY[key].predicted(case.right(inputs), **inputs)
    wrong = (not truth) if isinstance(truth, bool) else f"not {truth}"
    verdict = exercises.check(key, case.right(inputs), prediction=wrong, **inputs)
    assert verdict and "not what you predicted" in verdict.message


def test_an_unknown_exercise_is_named():
    with pytest.raises(KeyError, match="no exercise '99.9'"):
        exercises.check("99.9", 1)
