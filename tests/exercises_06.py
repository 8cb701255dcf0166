"""Hand-made inputs for the checks of notebook 06's exercises (tests/test_exercises.py)."""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy import stats

from helpers import ExerciseCase

#: Table II's runs of three seeds: translation net, FlowNet; per drive (t_rel m, r_rel deg)
RUNS = {"translation_subnet": [(0.20, 0.12, 0.10, 0.35), (0.22, 0.11, 0.09, 0.33),
                               (0.19, 0.13, 0.11, 0.34)],
        "flownet_subnet": [(0.23, 0.125, 0.08, 0.31), (0.21, 0.12, 0.10, 0.30),
                           (0.24, 0.13, 0.09, 0.32)]}
LABELS = {"t_rel_m": "t_rel (m)", "r_rel_deg": "r_rel (deg)"}


def table_ii_runs() -> dict:
    return {m: [{"04": {"t_rel_m": a, "r_rel_deg": b}, "10": {"t_rel_m": c, "r_rel_deg": d}}
                for a, b, c, d in seeds] for m, seeds in RUNS.items()}


def welch(inp, ddof=1, sign=1.0) -> pd.DataFrame:
    """The worked solution's table: t by scipy (by hand for another ddof) and the seeds."""
    runs, rows = inp["runs"], {}
    for s in ("04", "10"):
        for k, label in LABELS.items():
            a = np.array([r[s][k] for r in runs["translation_subnet"]])
            b = np.array([r[s][k] for r in runs["flownet_subnet"]])
            t = (stats.ttest_ind(a, b, equal_var=False).statistic if ddof == 1 else
                 (a.mean() - b.mean()) / np.sqrt(a.var(ddof=ddof) / 3 + b.var(ddof=ddof) / 3))
            sigma = np.sqrt((a.var(ddof=1) + b.var(ddof=1)) / 2)
            delta = abs(a.mean() - b.mean())
            rows[s, label] = {"t": sign * t, "seeds": 2 * (2 * sigma / delta) ** 2}
    return pd.DataFrame(rows).T


def drive(n=61):
    """A drive of n poses, 1 m a frame forward, turning left by 0.02 rad a frame."""
    poses, T = [], np.eye(4)
    step = np.eye(4)
    step[:3, :3] = [[np.cos(0.02), -np.sin(0.02), 0], [np.sin(0.02), np.cos(0.02), 0], [0, 0, 1]]
    step[0, 3] = 1.0
    for _ in range(n):
        poses.append(T.copy())
        T = T @ step
    return np.array(poses)


def eq5_inputs() -> dict:
    from pco.geometry import relative_poses, to_6dof

    poses = drive()
    truth = to_6dof(relative_poses(poses))
    rng = np.random.default_rng(6)
    # each head good at one half: small noise on it, larger and biased on the other
    noise = rng.normal(size=(2, *truth.shape))
    translation = truth + noise[0] * np.repeat([0.01, 0.004], 3) + np.repeat([0.0, 0.003], 3)
    flownet = truth + noise[1] * np.repeat([0.03, 0.0005], 3) + np.repeat([0.02, 0.0], 3)
    return {"poses": poses, "heads": {"translation net": translation, "FlowNet": flownet},
            "Tr": None, "lengths": (10, 20, 30)}


def combos(inp, swap=False, separable=False) -> pd.DataFrame:
    """The worked solution's table of the four combinations (p and q swapped, or the drift of
    each p head's own prediction, for the two mistakes)."""
    from pco.evaluation.metrics import evaluate_predictions

    rows = {}
    for p_from, p in inp["heads"].items():
        for q_from, q in inp["heads"].items():
            v = np.hstack([q[:, :3], p[:, 3:]]) if swap else np.hstack([p[:, :3], q[:, 3:]])
            r = evaluate_predictions(inp["poses"], v, Tr=inp["Tr"], lengths=inp["lengths"])
            rows[p_from, q_from] = {k: r[k] for k in ("t_rel_m", "r_rel_deg", "t_err_pct")}
    if separable:
        for p_from, q_from in rows:
            rows[p_from, q_from]["t_err_pct"] = rows[p_from, p_from]["t_err_pct"]
    return pd.DataFrame(rows).T.rename_axis(["p from", "q from"])


CASES = {
    "06.1": ExerciseCase(
        inputs=lambda: {"runs": table_ii_runs()},
        right=welch,
        wrong=[lambda inp: welch(inp, ddof=0),       # numpy's var: ddof 0
               lambda inp: welch(inp, sign=-1.0)],    # FlowNet minus translation
        prediction=lambda inp: bool((welch(inp)["t"].abs() > 2).any())),
    "06.2": ExerciseCase(
        inputs=eq5_inputs,
        right=combos,
        wrong=[lambda inp: combos(inp, swap=True),         # p taken from the q head
               lambda inp: combos(inp, separable=True)],   # t_err assumed separable
        prediction=lambda inp: bool(np.isclose(combos(inp).iloc[0]["t_err_pct"],
                                               combos(inp).iloc[1]["t_err_pct"], rtol=1e-3))),
}
