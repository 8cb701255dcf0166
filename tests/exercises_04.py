"""Hand-made inputs for the checks of notebook 04's exercises (tests/test_exercises.py)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import torch
from scipy.spatial.transform import Rotation

from helpers import ExerciseCase

from pco.geometry import EULER
from pco.models import pose_loss_terms

DATASETS = ("reverse off, mirror off", "reverse off, mirror on", "reverse on, mirror off",
            "reverse on, mirror on")
SIGN = np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])  # S T S: p_y, q_x, q_z change sign


# --- 04.1: the two heads of a run on its validation pairs --------------------------------

def _heads_inputs():
    rng = np.random.default_rng(4)
    y = np.concatenate([rng.normal([1.0, 0.0, 0.0], 0.3, (50, 3)), rng.normal(0, 0.01, (50, 3))], 1)
    noise = np.concatenate([rng.normal(0, 0.1, (2, 50, 3)), rng.normal(0, 0.002, (2, 50, 3))], 2)
    return {"heads": torch.tensor(y[None] + noise), "y": torch.tensor(y)}


def _terms(inp):
    return [v.item() for v in pose_loss_terms(inp["heads"], inp["y"])]


def _weight_right(inp):
    p, q = _terms(inp)
    return {"share": q / (p + q), "k_equal": p / q}


def _share_at_100(inp):
    p, q = _terms(inp)
    return {"share": 100 * q / (p + 100 * q), "k_equal": p / q}


def _k_upside_down(inp):
    p, q = _terms(inp)
    return {"share": q / (p + q), "k_equal": q / p}


# --- 04.2: the training pairs' targets, plain -------------------------------------------

def _targets_inputs():
    rng = np.random.default_rng(2)
    n = 20
    p = np.stack([rng.uniform(0.6, 1.5, n), rng.normal(0.01, 0.01, n), rng.normal(0, 0.01, n)], 1)
    q = np.stack([rng.normal(0, 0.002, n), rng.normal(0, 0.002, n), rng.normal(0.01, 0.02, n)], 1)
    return {"targets": np.concatenate([p, q], 1).astype(np.float32)}


def _reversed(y):
    """The inverse motion of each target, by a general matrix inverse."""
    out = []
    for v in np.asarray(y, dtype=float):
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = Rotation.from_euler(EULER, v[3:]).as_matrix(), v[:3]
        inv = np.linalg.inv(T)
        out.append(np.concatenate([inv[:3, 3], Rotation.from_matrix(inv[:3, :3]).as_euler(EULER)]))
    return np.array(out)


def _table(parts_of, y):
    rows = {name: [len(np.concatenate(parts))] + list(np.concatenate(parts).mean(axis=0))
            for name, parts in parts_of.items()}
    return pd.DataFrame(rows, index=["samples", "p_x (m)", "p_y (m)", "p_z (m)", "q_x (rad)",
                                     "q_y (rad)", "q_z (rad)"]).T


def _augment_right(inp):
    y = np.asarray(inp["targets"], dtype=float)
    back = _reversed(y)
    return _table({DATASETS[0]: [y], DATASETS[1]: [y, y * SIGN], DATASETS[2]: [y, back],
                   DATASETS[3]: [y, back, y * SIGN, back * SIGN]}, y)


def _reversed_by_negation(inp):
    y = np.asarray(inp["targets"], dtype=float)
    return _table({DATASETS[0]: [y], DATASETS[1]: [y, y * SIGN], DATASETS[2]: [y, -y],
                   DATASETS[3]: [y, -y, y * SIGN, -y * SIGN]}, y)


def _mirror_left_out(inp):
    right = _augment_right(inp)
    return {name: list(right.loc[DATASETS[0] if "mirror on" in name and "reverse off" in name
                                 else name].to_numpy()[1:]) for name in DATASETS}


CASES = {
    "04.1": ExerciseCase(inputs=_heads_inputs, right=_weight_right,
                         wrong=[_share_at_100, _k_upside_down],
                         prediction=lambda inp: bool(_weight_right(inp)["share"] < 0.01)),
    "04.2": ExerciseCase(inputs=_targets_inputs, right=_augment_right,
                         wrong=[_reversed_by_negation, _mirror_left_out],
                         prediction=lambda inp: {"p_y", "q_x", "q_z"}),
}
