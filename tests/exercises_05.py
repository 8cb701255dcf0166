"""Hand-made inputs for the checks of notebook 05's exercises (tests/test_exercises.py): a planar
drive, predictions with a seeded noise and bias, and the answers worked out by other paths than
the judges' (``evaluate_predictions``; matrices composed by hand; Umeyama's fit by hand)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from helpers import ExerciseCase


def rot(axis: int, angle: float) -> np.ndarray:
    """A 4x4 rotation about the Velodyne frame's axis 0 (x), 1 (y) or 2 (z)."""
    c, s = np.cos(angle), np.sin(angle)
    i, j = [a for a in range(3) if a != axis]
    T = np.eye(4)
    T[i, i], T[i, j], T[j, i], T[j, j] = c, -s, s, c
    return T


def chain(start: np.ndarray, steps) -> np.ndarray:
    """Dead reckoning by hand: T_0 = start, T_i+1 = T_i @ step_i."""
    poses = [start]
    for step in steps:
        poses.append(poses[-1] @ step)
    return np.array(poses)


def drive(n: int = 81, turn: float = 0.01) -> np.ndarray:
    """n poses, 1 m a frame forward, turning left by ``turn`` rad a frame."""
    step = rot(2, turn)
    step[0, 3] = 1.0
    return chain(np.eye(4), [step] * (n - 1))


def steps_of(poses) -> np.ndarray:
    return np.linalg.inv(poses[:-1]) @ poses[1:]


# ---------------------------------------------------------------- 05.1

def hybrid_inputs() -> dict:
    from pco.geometry import relative_poses, to_6dof

    truth = drive()
    rng = np.random.default_rng(5)
    est = to_6dof(relative_poses(truth))
    est[:, :3] += rng.normal(0, 0.03, (len(est), 3)) + [-0.04, 0.0, 0.0]   # 4 % too short
    est[:, 3:] += rng.normal(0, 0.0005, (len(est), 3)) + [0.0, 0.0, 0.0002]
    return {"truth": truth, "estimate": est, "Tr": None, "lengths": (10, 20, 30)}


def hybrids(inp, swap=False, own=False) -> dict:
    """The worked answer by evaluate_predictions (the swapped labels, or DeepPCO's own drift
    for both, for the two mistakes)."""
    from pco.evaluation.metrics import evaluate_predictions
    from pco.geometry import relative_poses, to_6dof

    gt, est = to_6dof(relative_poses(inp["truth"])), inp["estimate"]
    drift = {name: evaluate_predictions(inp["truth"], v, Tr=inp["Tr"],
                                        lengths=inp["lengths"])["t_err_pct"]
             for name, v in (("translation", np.hstack([est[:, :3], gt[:, 3:]])),
                             ("rotation", np.hstack([gt[:, :3], est[:, 3:]])),
                             ("own", est))}
    if own:
        return {"translation": drift["own"], "rotation": drift["own"]}
    return ({"translation": drift["rotation"], "rotation": drift["translation"]} if swap
            else {"translation": drift["translation"], "rotation": drift["rotation"]})


# ---------------------------------------------------------------- 05.2

def yaw_inputs() -> dict:
    return {"truth": drive(121, turn=0.005), "Tr": None, "lengths": (10, 20, 40),
            "eps_deg": 0.1}


def yaw_drift(inp, eps=None, axis: int = 2) -> pd.Series:
    """t_err per length with a constant error about ``axis`` composed into every true step
    (a planar drive: adding eps to the yaw angle is the step times Rz(eps))."""
    from pco.evaluation.metrics import kitti_segment_errors

    eps = np.radians(inp["eps_deg"]) if eps is None else eps
    truth = inp["truth"]
    est = chain(truth[0], [s @ rot(axis, eps) for s in steps_of(truth)])
    curve = kitti_segment_errors(truth, est, inp["lengths"], min_segments=1)
    return pd.Series(curve["t_err_pct"], index=curve["length_m"])


# ---------------------------------------------------------------- 05.3

def ate_inputs() -> dict:
    truth = drive(61, turn=0.02)
    rng = np.random.default_rng(3)
    steps = steps_of(truth)
    noisy = [s @ rot(2, rng.normal(0, 0.002)) for s in steps]              # heading noise
    slow = [s.copy() for s in steps]
    for s in slow:                                                          # 10 % too short
        s[:3, 3] *= 0.9
    return {"truth": truth, "trajectories": {"noisy": chain(truth[0], noisy),
                                             "slow": chain(truth[0], slow)}}


def umeyama(gt_xyz, est_xyz):
    """The rigid motion (R, t) that moves est onto gt best, least squares (Umeyama 1991)."""
    mu_g, mu_e = gt_xyz.mean(axis=0), est_xyz.mean(axis=0)
    U, _, Vt = np.linalg.svd((gt_xyz - mu_g).T @ (est_xyz - mu_e) / len(gt_xyz))
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))])
    R = U @ D @ Vt
    return R, mu_g - R @ mu_e


def ate_by_hand(inp, swap=False, per_axis=False) -> pd.DataFrame:
    """ATE and RPE_t by hand (ATE and ATE aligned swapped, or RPE over the three axes: t_rel,
    for the two mistakes)."""
    truth, rows = inp["truth"], {}
    for name, est in inp["trajectories"].items():
        R, t = umeyama(truth[:, :3, 3], est[:, :3, 3])
        fit = np.eye(4)
        fit[:3, :3], fit[:3, 3] = R, t
        ate = [np.sqrt(np.mean(np.sum((p[:, :3, 3] - truth[:, :3, 3]) ** 2, axis=1)))
               for p in (est, fit @ est)]
        rpe = [np.sqrt(np.mean(np.sum((np.linalg.inv(steps_of(truth)) @ steps_of(p))[:, :3, 3]
                                      ** 2, axis=1)) / (3 if per_axis else 1))
               for p in (est, fit @ est)]
        rows[name] = {"ATE (m)": ate[swap], "ATE aligned (m)": ate[not swap],
                      "RPE (m)": rpe[0], "RPE aligned (m)": rpe[1]}
    return pd.DataFrame(rows).T


def largest_fall(inp) -> str:
    t = ate_by_hand(inp)
    return str((t["ATE (m)"] - t["ATE aligned (m)"]).idxmax())


CASES = {
    "05.1": ExerciseCase(
        inputs=hybrid_inputs,
        right=hybrids,
        wrong=[lambda inp: hybrids(inp, swap=True),      # the two hybrids' names swapped
               lambda inp: hybrids(inp, own=True)],       # DeepPCO's own drift for both
        prediction=lambda inp: max(hybrids(inp).items(), key=lambda kv: kv[1])[0]),
    "05.2": ExerciseCase(
        inputs=yaw_inputs,
        right=yaw_drift,
        wrong=[lambda inp: yaw_drift(inp, eps=inp["eps_deg"]),    # 0.1 added as radians
               lambda inp: yaw_drift(inp, axis=0)],                # about x: the roll
        prediction=lambda inp: "grows"),
    "05.3": ExerciseCase(
        inputs=ate_inputs,
        right=ate_by_hand,
        wrong=[lambda inp: ate_by_hand(inp, swap=True),       # aligned and plain swapped
               lambda inp: ate_by_hand(inp, per_axis=True)],   # RPE as t_rel (over 3 axes)
        prediction=largest_fall),
}
