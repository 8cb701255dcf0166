"""Hand-made inputs for the checks of notebook 09's exercises (tests/test_exercises.py)."""

from __future__ import annotations

import pandas as pd

from helpers import ExerciseCase


# ---------------------------------------------------------------- 09.1: steps at equal epochs
def steps_inputs() -> dict:
    # 4 copies at batch 16: 10 pairs are 2.5 batches, an epoch of 3 steps (the last one partial)
    return {"pairs": [10, 25, 70], "copies": 4, "batch": 16, "epochs": 6}


def steps(inp, copies=None) -> pd.Series:
    """The worked solution's steps, by integer arithmetic: epochs x ceil(c n / B)."""
    c = inp["copies"] if copies is None else copies
    return pd.Series({n: inp["epochs"] * -(-c * n // inp["batch"]) for n in inp["pairs"]},
                     name="steps at equal epochs")


# ---------------------------------------------------------------- 09.2: the tails' gap
#: pairs -> two seeds of (held-out t_rel, tail t_rel), m; the mean-motion predictor's per point
RUNS = {100: [(0.30, 0.10), (0.32, 0.12)], 200: [(0.28, 0.06), (0.30, 0.05)],
        400: [(0.24, 0.10), (0.22, 0.09)]}
MEAN_MOTION = {100: (0.20, 0.30), 200: (0.19, 0.28), 400: (0.20, 0.31)}


def gap_inputs() -> dict:
    rows = [{"pairs": n, "seed": s, "deeppco": held, "tail_deeppco": tail,
             "mean_motion": MEAN_MOTION[n][0], "tail_mean_motion": MEAN_MOTION[n][1]}
            for n, seeds in RUNS.items() for s, (held, tail) in enumerate(seeds)]
    return {"runs": pd.DataFrame(rows).set_index(["pairs", "seed"])}


def gap(inp, sign=1.0) -> pd.Series:
    """The worked solution's gaps, by hand from the dict above: mean over seeds of the held-out
    ratio minus the tail ratio."""
    return pd.Series({n: sign * sum(h / MEAN_MOTION[n][0] - t / MEAN_MOTION[n][1]
                                    for h, t in seeds) / len(seeds)
                      for n, seeds in RUNS.items()})


def metres(inp) -> pd.Series:
    """A wrong answer: the gap in metres, not in ratios to the mean-motion predictor."""
    return pd.Series({n: sum(h - t for h, t in seeds) / len(seeds) for n, seeds in RUNS.items()})


CASES = {
    "09.1": ExerciseCase(inputs=steps_inputs, right=steps,
                         wrong=[lambda inp: steps(inp, copies=1),
                                lambda inp: pd.Series({n: 2094 for n in inp["pairs"]})],
                         prediction=lambda inp: 6),
    # gaps 1.183, 1.330, 0.843: up, then down, so not at every step
    "09.2": ExerciseCase(inputs=gap_inputs, right=gap,
                         wrong=[lambda inp: gap(inp, sign=-1.0), metres],
                         prediction=lambda inp: False),
}
