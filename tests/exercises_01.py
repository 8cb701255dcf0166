"""Hand-made inputs for the checks of notebook 01's exercises (tests/test_exercises.py)."""

from __future__ import annotations

from helpers import ExerciseCase  # noqa: F401

CASES: dict = {}
