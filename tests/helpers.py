"""Hand-made rows of the studies' tables, shared by the tests of the studies and the verdicts."""

from __future__ import annotations


def robustness_row(kind: str, level, method: str, sequence: str, t_rel: float) -> dict:
    """One row of ``pco.studies.robustness.study``'s table: the fields the curves and verdicts read."""
    return {"kind": kind, "level": level, "method": method, "sequence": sequence,
            "t_rel_m": t_rel}


def robustness_rows(kind: str, curves: dict, sequence: str = "04") -> list[dict]:
    """Rows of one drive: ``curves`` is method -> {level: t_rel}, clean level first."""
    return [robustness_row(kind, level, method, sequence, v)
            for method, values in curves.items() for level, v in values.items()]


def prior_rows(counts: dict, method: str, t_err: float = 1.0) -> list[dict]:
    """Rows of ``pco.studies.learned_prior.study``'s skip sweep of drive 10: ``counts`` is skip ->
    registration failures of ``method``."""
    return [{"drive": f"10, every {k}", "skip": k, "method": method, "failures": n,
             "t_err_pct": t_err} for k, n in counts.items()]


class ExerciseCase:
    """The three cases every exercise's check is tested on (tests/test_exercises.py), on
    hand-made inputs: ``inputs()`` the keywords the notebook passes ``check``; ``right(inputs)``
    the worked solution's answer on them; ``wrong``: two wrong answers (functions of the inputs),
    the plausible mistake first; ``prediction(inputs)``, for a "predict first" question, the
    prediction the answer bears out."""

    def __init__(self, inputs, right, wrong, prediction=None):
        assert len(wrong) == 2, "two wrong answers per check, the plausible one first"
        self.inputs, self.right, self.wrong, self.prediction = inputs, right, tuple(wrong), prediction
