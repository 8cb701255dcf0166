"""The exercises of notebook 05-evaluation: each judge computes what is right from the inputs the
notebook passes it (see ``pco.exercises``).

* 05.1 takes the ground-truth ``truth`` poses (N, 4, 4) of a drive, DeepPCO's ``estimate`` of
  its relative poses (N-1, 6), ``Tr`` and the KITTI segment ``lengths``, and judges the drift
  ``t_err`` of the two hybrids: DeepPCO's translations with the true rotations, the true
  translations with DeepPCO's rotations.
* 05.2 takes ``truth``, ``Tr``, ``lengths`` and ``eps_deg``, and judges ``t_err`` per segment
  length of the true relative poses with a constant yaw error added.
* 05.3 takes ``truth`` and ``trajectories`` (name -> (N, 4, 4) estimated poses), and judges
  ATE and RPE with and without the rigid alignment (``ate_rpe``, evo's).
"""

from __future__ import annotations

import numpy as np

from pco.exercises import exercise

#: relative tolerance of a computed number (float32 predictions integrate to about 1e-7)
RTOL = 1e-4
#: the columns of 05.3's table
ATE_COLUMNS = ("ATE (m)", "ATE aligned (m)", "RPE (m)", "RPE aligned (m)")


def _close(a, b) -> bool:
    return bool(np.allclose(np.asarray(a, float), np.asarray(b, float), rtol=RTOL, atol=1e-9))


def _drift(truth, relative, Tr=None, lengths=None, per_length=False):
    """The KITTI devkit metric (Section V-E) of ``relative`` (N-1, 6) integrated from the true
    first pose, in the camera frame when ``Tr`` is given: t_err (%), or per segment length
    (``kitti_segment_errors``, every length that holds a segment)."""
    from pco.data.kitti import velodyne_to_camera
    from pco.evaluation.metrics import KITTI_LENGTHS, kitti_metrics, kitti_segment_errors
    from pco.geometry import from_6dof, integrate

    truth = np.asarray(truth, dtype=np.float64)
    est = integrate(from_6dof(np.asarray(relative, dtype=np.float64)), start=truth[0])
    if Tr is not None:
        truth, est = velodyne_to_camera(truth, Tr), velodyne_to_camera(est, Tr)
    lengths = KITTI_LENGTHS if lengths is None else lengths
    if per_length:
        return kitti_segment_errors(truth, est, lengths, min_segments=1)
    return kitti_metrics(truth, est, lengths)["t_err_pct"]


def _truth_6dof(truth):
    from pco.geometry import relative_poses, to_6dof

    return to_6dof(relative_poses(np.asarray(truth, dtype=np.float64)))


# ------------------------------------------------ 05.1 true rotation, predicted translation

HYBRID_FORM = ('give a dict {"translation": t_err (%) of DeepPCO\'s translations with the true '
               'rotations, "rotation": t_err (%) of the true translations with DeepPCO\'s '
               "rotations}")


def hybrids(truth, estimate, Tr=None, lengths=None) -> dict[str, float]:
    """t_err (%) of [p_hat, q] ("translation") and [p, q_hat] ("rotation")."""
    gt, est = _truth_6dof(truth), np.asarray(estimate, dtype=np.float64)
    return {"translation": _drift(truth, np.hstack([est[:, :3], gt[:, 3:]]), Tr, lengths),
            "rotation": _drift(truth, np.hstack([gt[:, :3], est[:, 3:]]), Tr, lengths)}


def _hybrid_pair(answer):
    """(translation, rotation) floats of a dict answer, or a hint (a str)."""
    if not isinstance(answer, dict) or set(answer) != {"translation", "rotation"}:
        keys = sorted(map(str, answer)) if isinstance(answer, dict) else None
        return (f"The answer is a {type(answer).__name__}"
                + (f" with the keys {keys}" if keys is not None else "") + f"; {HYBRID_FORM}.")
    try:
        return float(answer["translation"]), float(answer["rotation"])
    except (TypeError, ValueError):
        return f"A value of the dict is not a number; {HYBRID_FORM}."


def _hybrid_why(answer, truth, estimate, Tr=None, lengths=None):
    t, r = hybrids(truth, estimate, Tr, lengths).values()
    return (f"Integration composes the rotations on their own (R_1 R_2 ... R_n), so with the true "
            f"rotations the heading is the true one whatever the translations: the first hybrid's "
            f"drift ({t:.2f} %) comes from the translations alone, the second's ({r:.2f} %) from "
            f"the rotations alone, and here the {'translation' if t > r else 'rotation'} "
            "dominates.")


def _dominant(answer, truth, estimate, Tr=None, lengths=None) -> str:
    t, r = hybrids(truth, estimate, Tr, lengths).values()
    return "translation" if t > r else "rotation"


@exercise("05.1", "true rotation, predicted translation", why=_hybrid_why, predicted=_dominant)
def hybrid_drift(answer, truth, estimate, Tr=None, lengths=None):
    """The KITTI t_err (%, Section V-E) of DeepPCO's translations with the true rotations and of
    the true translations with DeepPCO's rotations, each integrated from the true first pose
    (as ``evaluate_predictions``), within RTOL."""
    pair = _hybrid_pair(answer)
    if isinstance(pair, str):
        return pair
    right = hybrids(truth, estimate, Tr, lengths)
    t, r = right["translation"], right["rotation"]
    if _close(pair, (t, r)):
        return None
    if _close(pair, (r, t)):
        return ('The two are swapped: "translation" is the hybrid whose translations are '
                "DeepPCO's, with the true rotations ([p_hat, q]).")
    own = _drift(truth, estimate, Tr, lengths)
    if _close(pair[0], own) or _close(pair[1], own):
        return ("A value is DeepPCO's own t_err: in each hybrid one half of every relative pose "
                "(the rotation or the translation) is the truth's.")
    if _close(pair, (t / 100, r / 100)):
        return "These are fractions: t_err is in %, 100 times the mean error per metre."
    return ("Compare with evaluate_predictions(truth, hybrid, Tr=Tr, lengths=lengths)"
            "['t_err_pct'] of each hybrid, built with np.hstack from three columns of one and "
            "three of the other.")


# ------------------------------------------------ 05.2 a constant yaw error

YAW_FORM = ("give a dict {segment length (m): t_err (%)} or a pandas Series indexed by the length, "
            "one value per length kitti_segment_errors(..., min_segments=1) holds")


def yaw_curve(truth, Tr=None, lengths=None, eps: float = 0.0, axis: int = 5) -> dict:
    """``kitti_segment_errors`` of the true relative poses with ``eps`` (rad) added to Euler
    angle ``axis`` (5: yaw) of every one."""
    rel = _truth_6dof(truth)
    rel[:, axis] += eps
    return _drift(truth, rel, Tr, lengths, per_length=True)


def _as_curve(answer):
    """{length: t_err} of a dict or Series answer, or a hint."""
    import pandas as pd

    if isinstance(answer, pd.Series):
        answer = answer.to_dict()
    if not isinstance(answer, dict):
        return f"The answer is a {type(answer).__name__}; {YAW_FORM}."
    try:
        return {float(k): float(v) for k, v in answer.items()}
    except (TypeError, ValueError):
        return f"A key or a value is not a number; {YAW_FORM}."


def _yaw_why(answer, truth, Tr=None, lengths=None, eps_deg=0.1):
    c = yaw_curve(truth, Tr, lengths, np.radians(eps_deg))
    return (f"The heading error grows by eps every frame, so the sideways error of the position is "
            f"the sum of all the heading errors so far: it grows with the square of the distance, "
            f"and t_err (per metre) grows with the segment, from {c['t_err_pct'][0]:.2f} % at "
            f"{c['length_m'][0]:g} m to {c['t_err_pct'][-1]:.2f} % at {c['length_m'][-1]:g} m, "
            "while r_err, the heading error per metre, stays the same.")


def _grows(answer, truth, Tr=None, lengths=None, eps_deg=0.1) -> str:
    """"grows" when the longest segments' t_err is over 1.2 times the shortest's, else "flat"."""
    t = yaw_curve(truth, Tr, lengths, np.radians(eps_deg))["t_err_pct"]
    return "grows" if t[-1] > 1.2 * t[0] else "flat"


@exercise("05.2", "a constant yaw error, and drift against length", why=_yaw_why,
          predicted=_grows)
def yaw_drift(answer, truth, Tr=None, lengths=None, eps_deg=0.1):
    """t_err (%) per segment length (the devkit's ``*_tl``, Section V-E) of the true relative
    poses with ``eps_deg`` added to every yaw (the last Euler angle, in rad), integrated from
    the true first pose; every length that holds a segment, within RTOL."""
    curve = _as_curve(answer)
    if isinstance(curve, str):
        return curve
    right = yaw_curve(truth, Tr, lengths, np.radians(eps_deg))
    held = [float(L) for L in right["length_m"]]
    if sorted(curve) != held:
        return (f"The answer has the lengths {sorted(curve)}; {YAW_FORM}: here {held} m.")
    given = [curve[L] for L in held]
    if _close(given, right["t_err_pct"]):
        return None
    if _close(given, right["r_err_deg_per_100m"]):
        return "These are r_err (deg/100 m); the question asks t_err (%)."
    if _close(given, yaw_curve(truth, Tr, lengths, eps_deg)["t_err_pct"]):
        return (f"The error was added as {eps_deg:g} rad: the Euler angles are in radians, so add "
                f"np.radians({eps_deg:g}).")
    for axis, name in ((3, "roll"), (4, "pitch")):
        if _close(given, yaw_curve(truth, Tr, lengths, np.radians(eps_deg), axis)["t_err_pct"]):
            return (f"The error was added to the {name} (column {axis}); the yaw is the last Euler "
                    "angle, column 5 of [p, q].")
    return ("Compare with kitti_segment_errors(G, P, lengths, min_segments=1)['t_err_pct'], G "
            "and P in the camera frame, P integrated from the true first pose.")


# ------------------------------------------------ 05.3 ATE and RPE, aligned or not

ATE_FORM = ("give a pandas DataFrame indexed by the trajectories' names with the columns "
            '"ATE (m)", "ATE aligned (m)", "RPE (m)" and "RPE aligned (m)" (ate_rpe without and '
            "with align=True)")


def ate_table(truth, trajectories, correct_scale: bool = False):
    """name -> the four columns, from ``ate_rpe`` (evo) without and with the alignment."""
    import pandas as pd

    from pco.evaluation.metrics import ate_rpe

    rows = {}
    for name, est in trajectories.items():
        plain = ate_rpe(truth, est)
        fitted = ate_rpe(truth, est, align=True, correct_scale=correct_scale)
        rows[name] = dict(zip(ATE_COLUMNS, (plain["ate_rmse_m"], fitted["ate_rmse_m"],
                                            plain["rpe_t_rmse_m"], fitted["rpe_t_rmse_m"])))
    return pd.DataFrame(rows).T


def _as_ate(answer, names):
    """The answer's four columns, rows in ``names``' order, or a hint."""
    import pandas as pd

    if isinstance(answer, dict):
        try:
            answer = pd.DataFrame.from_dict(answer, orient="index")
        except (TypeError, ValueError):
            return ("The answer is a dict that is not one of rows {name: {column: value}}; "
                    f"{ATE_FORM}.")
    if not isinstance(answer, pd.DataFrame):
        return f"The answer is a {type(answer).__name__}; {ATE_FORM}."
    missing = [c for c in ATE_COLUMNS if c not in answer.columns]
    if missing or set(answer.index) != set(names):
        return (f"The answer has the rows {list(answer.index)} and the columns "
                f"{list(answer.columns)}; {ATE_FORM}: one row per trajectory, {list(names)}.")
    try:
        return answer.loc[list(names), list(ATE_COLUMNS)].astype(float)
    except (TypeError, ValueError):
        return f"A value is not a number; {ATE_FORM}."


def _largest_fall(answer, truth, trajectories) -> str:
    t = ate_table(truth, trajectories)
    return str((t["ATE (m)"] - t["ATE aligned (m)"]).idxmax())


def _ate_why(answer, truth, trajectories):
    t = ate_table(truth, trajectories)
    best = (t["ATE (m)"] - t["ATE aligned (m)"]).idxmax()
    return (f"The alignment is the rigid motion that fits the positions best, the identity (no "
            f"alignment) among the candidates, so it can only lower ATE ({best}'s falls most, "
            f"{t.loc[best, 'ATE (m)']:.3f} -> {t.loc[best, 'ATE aligned (m)']:.3f} m); RPE "
            "compares each step P_i^-1 P_i+1 with the true one, and a rigid motion of the whole "
            "trajectory cancels in every step, so RPE stays as it was.")


@exercise("05.3", "ATE and RPE, aligned or not", why=_ate_why, predicted=_largest_fall)
def ate_alignment(answer, truth, trajectories):
    """ATE (the RMSE of the positions) and RPE_t (the RMSE of the step errors' translations) of
    each trajectory, without and with the SE(3) alignment of ``evo_ape --align`` (Umeyama, no
    scale), as ``ate_rpe`` computes them, within RTOL."""
    frame = _as_ate(answer, list(trajectories))
    if isinstance(frame, str):
        return frame
    right = ate_table(truth, trajectories)
    if _close(frame.to_numpy(), right.to_numpy()):
        return None
    a, b = (frame[c].to_numpy() for c in ("ATE (m)", "ATE aligned (m)"))
    if _close(a, right["ATE aligned (m)"]) and _close(b, right["ATE (m)"]):
        return ('The columns "ATE (m)" and "ATE aligned (m)" are swapped: the alignment can '
                "only lower ATE.")
    scaled = ate_table(truth, trajectories, correct_scale=True)
    if _close(b, scaled["ATE aligned (m)"]):
        return ("That alignment also scaled the trajectory (Sim(3), correct_scale=True); "
                "evo_ape --align fits a rigid motion only: align=True alone.")
    for col in ("RPE (m)", "RPE aligned (m)"):
        if _close(frame[col] * np.sqrt(3), right[col]):
            return (f'The column "{col}" is t_rel, the RMSE over the three axes: RPE_t is '
                    "the RMSE of the Euclidean norm of each step's error, sqrt(3) t_rel.")
    return ("Compare with ate_rpe(truth, poses) and ate_rpe(truth, poses, align=True): their "
            "ate_rmse_m and rpe_t_rmse_m, one row per trajectory.")
