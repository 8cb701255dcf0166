"""The exercises of notebook 09-learning-curve: each judge computes what is right from the inputs
the notebook passes it (see ``pco.exercises``).

* 09.1 takes the curve's ``pairs``, the ``copies`` of a pair (reversed, mirrored), the ``batch``
  size and the recipe's ``epochs``, and judges the optimizer steps each point would take had
  every run trained for the recipe's epochs.
* 09.2 takes ``runs``, the curve's runs (a DataFrame indexed by (pairs, seed) with the columns
  ``deeppco``, ``mean_motion``, ``tail_deeppco``, ``tail_mean_motion``: t_rel in m), and judges
  the mean gap per point between a run's held-out ratio and its tail ratio.
"""

from __future__ import annotations

import math

import numpy as np

from pco.exercises import exercise


def _by_pairs(answer, form: str):
    """{pairs: float} of a Series or dict keyed by the pairs, or a hint."""
    import pandas as pd

    if isinstance(answer, pd.DataFrame) and answer.shape[1] == 1:
        answer = answer.iloc[:, 0]
    if isinstance(answer, pd.Series):
        if answer.index.nlevels > 1:
            return ("the answer has one value per run (its index has several levels); give one "
                    f"per point, the mean over its seeds; {form}")
        answer = answer.to_dict()
    if not isinstance(answer, dict):
        return f"the answer is a {type(answer).__name__}; {form}"
    out = {}
    for key, value in answer.items():
        try:
            out[int(key)] = float(value)
        except (TypeError, ValueError):
            return f"at {key!r}: {value!r} or its key is not a number; {form}"
    return out


def _close(got: dict, want: dict, rtol: float, atol: float) -> bool:
    return all(abs(got[n] - w) <= atol + rtol * abs(w) for n, w in want.items())


# ---------------- 09.1 what equal epochs would have cost

STEPS_FORM = ("give a pandas Series (or a dict) indexed by the curve's pairs (cfg.curve.pairs), "
              "each value the optimizer steps that point would take at the recipe's epochs: "
              "epochs x the batches of one epoch")


def _equal_epochs(pairs, copies, batch, epochs) -> dict:
    """pairs -> epochs x ceil(copies x pairs / batch): an epoch's last, partial batch is a step."""
    return {int(n): int(epochs) * math.ceil(copies * n / batch) for n in pairs}


@exercise("09.1", "what equal epochs would have cost",
          why=lambda answer, pairs, copies, batch, epochs: _steps_why(pairs, copies, batch, epochs),
          predicted=lambda answer, pairs, copies, batch, epochs: _spread(
              _equal_epochs(pairs, copies, batch, epochs)))
def equal_epochs(answer, pairs, copies, batch, epochs):
    """The steps of each point at equal epochs: E ceil(c n / B), c the copies of a pair (the
    reversed and mirrored pairs of ``train.reverse_aug``, ``train.mirror_aug``), B the batch,
    E the recipe's epochs; exact (they are whole steps)."""
    got = _by_pairs(answer, STEPS_FORM)
    if isinstance(got, str):
        return got
    want = _equal_epochs(pairs, copies, batch, epochs)
    if set(got) != set(want):
        return (f"the index should be the curve's pairs that have a tail {sorted(want)}; yours "
                f"is {sorted(got)}")
    if _close(got, want, 0, 0.5):
        return None
    if _close(got, _equal_epochs(pairs, 1, batch, epochs), 0, 0.5):
        return (f"an epoch sees each pair {copies} times (c: reversed and mirrored copies), so it "
                f"has ceil({copies} n / B) batches")
    if _close(got, {n: epochs * (copies * n // batch) for n in want}, 0, 0.5):
        return "an epoch's last, partial batch is a step too: ceil, not floor"
    if _close(got, _equal_epochs(pairs, copies, batch, 1), 0, 0.5):
        return f"that is one epoch's batches; the recipe trains {epochs} epochs"
    values = list(got.values())
    if max(values) <= 1.1 * min(values):
        return ("your steps are (about) the same at every point: that is the curve's own design, "
                "which holds the steps equal; at equal epochs they grow with the pairs")
    return (f"at {min(want):,} pairs you give {got[min(want)]:,.0f} steps; {epochs} epochs of "
            f"ceil(c n / B) batches (c = {copies}, B = {batch}) are {want[min(want)]:,}")


def _spread(want: dict) -> int:
    """How many times the smallest point's steps the largest would take, to a whole number."""
    return int(round(want[max(want)] / want[min(want)]))


def _steps_why(pairs, copies, batch, epochs) -> str:
    want = _equal_epochs(pairs, copies, batch, epochs)
    small, large = min(want), max(want)
    ratio, pairs = want[large] / want[small], large / small
    return (f"{epochs} epochs of ceil({copies} n / {batch}) batches: {want[small]:,} steps at "
            f"{small:,} pairs, {want[large]:,} at {large:,}: {ratio:.1f} times as many, "
            + ("the pairs' own ratio" if np.isclose(ratio, pairs) else
               f"for {pairs:.1f} times the pairs (the difference is each epoch's last, partial "
               "batch)")
            + ". Equal epochs would train the larger sets longer too.")


# ---------------- 09.2 the gap between the tails and the held-out drives

GAP_FORM = ("give a pandas Series (or a dict) indexed by the pairs, each value the mean over the "
            "point's seeds of (held-out t_rel / held-out mean motion's) - (tail t_rel / tail "
            "mean motion's), at the points that have a tail")
COLUMNS = ("deeppco", "mean_motion", "tail_deeppco", "tail_mean_motion")


def _gaps(runs, sign: float = 1.0) -> dict:
    """pairs -> the mean over seeds of the held-out ratio minus the tail ratio, at the points
    that have a tail (the largest, every pair trained on, may have none)."""
    held = runs["deeppco"] / runs["mean_motion"]
    tail = runs["tail_deeppco"] / runs["tail_mean_motion"]
    gap = (sign * (held - tail)).dropna().groupby(level="pairs").mean()
    return {int(n): float(v) for n, v in gap.items()}


@exercise("09.2", "the gap between the tails and the held-out drives",
          why=lambda answer, runs: _gap_why(runs),
          predicted=lambda answer, runs: _falls_each_step(_gaps(runs)))
def tail_gap(answer, runs):
    """The gap of each point, the mean over its seeds of (t_rel / the mean-motion predictor's) on
    the held-out drives minus the same on the run's validation tail, from the runs (within 1 %
    and 0.002)."""
    missing = [c for c in COLUMNS if c not in getattr(runs, "columns", ())]
    if missing:
        return f"the runs given to the check lack the columns {missing}: pass the notebook's runs"
    got = _by_pairs(answer, GAP_FORM)
    if isinstance(got, str):
        return got
    want = _gaps(runs)
    if set(got) != set(want):
        return (f"the index should be the curve's pairs that have a tail {sorted(want)}; yours "
                f"is {sorted(got)}")
    if _close(got, want, 1e-2, 2e-3):
        return None
    if _close(got, _gaps(runs, -1.0), 1e-2, 2e-3):
        return "the sign: the gap is the held-out ratio minus the tail ratio"
    raw = (runs["deeppco"] - runs["tail_deeppco"]).dropna().groupby(level="pairs").mean()
    if _close(got, {int(n): float(v) for n, v in raw.items()}, 1e-2, 2e-3):
        return ("these are differences of t_rel in metres; each side is a ratio to its own "
                "mean-motion predictor (held-out drives and tail differ in speed and length)")
    n = min(want)
    return (f"at {n:,} pairs you give {got[n]:+.3f}, the runs give {want[n]:+.3f}: compare "
            "runs['deeppco'] / runs['mean_motion'] with runs['tail_deeppco'] / "
            "runs['tail_mean_motion'], run by run, then average over the seeds")


def _falls_each_step(gap: dict) -> bool:
    values = [gap[n] for n in sorted(gap)]
    return bool(np.all(np.diff(values) < 0))


def _gap_why(runs) -> str:
    gap = _gaps(runs)
    shown = ", ".join(f"{gap[n]:+.3f} at {n:,}" for n in sorted(gap))
    return (f"The gaps are {shown} pairs: "
            + ("they fall at every step." if _falls_each_step(gap) else
               "they do not fall at every step from one size to the next."))
