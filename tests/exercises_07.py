"""Hand-made inputs for the checks of notebook 07's exercises (tests/test_exercises.py)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from helpers import ExerciseCase


def pose(x=0.0, y=0.0, yaw=0.0) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = [[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]]
    T[:2, 3] = x, y
    return T


def street(seed=7) -> np.ndarray:
    """World points of a street: the road, two walls (one wavy) and poles."""
    rng = np.random.default_rng(seed)
    x = rng.uniform(-10, 50, (3, 3000))
    road = np.c_[x[0], rng.uniform(-8, 8, 3000), np.full(3000, -1.7)]
    right = np.c_[x[1], np.full(3000, -8.0), rng.uniform(-1.7, 3, 3000)]
    left = np.c_[x[2], 8 + 0.5 * np.sin(x[2] / 2), rng.uniform(-1.7, 3, 3000)]
    poles = [np.c_[px + 0.3 * np.cos(a), py + 0.3 * np.sin(a), rng.uniform(-1.7, 2.5, 60)]
             for (px, py), a in zip(rng.uniform([-5, -7], [45, 7], (20, 2)),
                                    rng.uniform(0, 2 * np.pi, (20, 60)))]
    return np.vstack([road, right, left, *poles])


class Scans(list):
    """Scans (sensor frame) with the drive's true ``poses``, as ``run_kiss_icp`` reads them."""

    poses: np.ndarray


def drive_scans(n=6) -> Scans:
    """A drive of n scans, 1 m a frame with a slow turn and a 3 m jump at scan 4: constant
    velocity's guess is 3 m off there."""
    from pco.geometry import inverse, transform_points

    world = street()
    poses = np.array([pose(1.0 * i + (3.0 if i >= 4 else 0.0), 0.0, 0.03 * i) for i in range(n)])
    scans = Scans()
    for T in poses:
        local = transform_points(inverse(T), world)
        scans.append(local[np.linalg.norm(local[:, :2], axis=1) < 40])
    scans.poses = poses
    return scans


def oracle_failures(inp) -> int:
    """The worked solution: KISS-ICP from the true motions, its failures counted."""
    from pco.evaluation.icp import run_kiss_icp
    from pco.geometry import relative_poses
    from pco.studies.learned_prior import failures

    scans = inp["scans"]
    est = scans.poses[0] @ run_kiss_icp(scans, guesses=relative_poses(scans.poses), **inp["icp"])
    return failures(scans.poses, est, inp["max_t_m"], inp["max_r_deg"])


def smooth_drive(n=97) -> np.ndarray:
    """Poses of a drive whose speed and yaw rate change smoothly."""
    poses, T = [], np.eye(4)
    for i in range(n):
        poses.append(T.copy())
        T = T @ pose(0.7 + 0.1 * np.sin(i / 15), 0.0, 0.01 + 0.02 * np.sin(i / 20))
    return np.array(poses)


def cv_error(poses) -> float:
    """Mean translation of 'the last motion again' (the worked solution's function)."""
    from pco.geometry import inverse, relative_poses

    delta = relative_poses(poses)
    return np.linalg.norm((inverse(delta[:-1]) @ delta[1:])[:, :3, 3], axis=1).mean()


def motion_ratio(inp) -> float:
    """The plausible slip: how much the motion grows, not its change."""
    from pco.geometry import relative_poses

    step = [np.linalg.norm(relative_poses(p)[:, :3, 3], axis=1).mean()
            for p in (inp["poses"][::inp["skip"]], inp["poses"])]
    return step[0] / step[1]


def growth_exponent(inp) -> int:
    """The worked solution's reading: Delta i (1) or Delta i^2 (2), the closer on a log scale."""
    g, skip = cv_error(inp["poses"][::inp["skip"]]) / cv_error(inp["poses"]), inp["skip"]
    return min((1, 2), key=lambda e: abs(np.log(g / skip**e)))


#: per drive and method, each frame pair's (translation error m, rotation error deg)
ERRORS = {
    ("10, every scan", "kiss-icp"): [(0.3, 0), (0, 0), (0, 0), (0, 0)],
    ("10, every scan", "kiss-icp + deeppco"): [(0, 0), (0, 1.5), (0, 0), (0, 0)],
    ("10, every 2nd scan", "kiss-icp"): [(0.3, 0), (0.7, 0), (0, 0), (0, 0)],
    ("10, every 2nd scan", "kiss-icp + deeppco"): [(0, 5.0), (0.7, 0), (0, 0), (0, 0)],
    ("10, every 3rd scan", "kiss-icp"): [(1.5, 0), (0.7, 3.0), (0.3, 1.5), (0, 0)],
    ("10, every 3rd scan", "kiss-icp + deeppco"): [(0.7, 5.0), (1.5, 0), (0, 0), (0, 0)],
}
SKIPS = {"10, every scan": 1, "10, every 2nd scan": 2, "10, every 3rd scan": 3}


def threshold_inputs() -> dict:
    """Trajectories whose frame errors are ERRORS exactly, and the study's rows of them."""
    from pco.studies.learned_prior import failures

    gt = np.array([pose(float(i)) for i in range(5)])
    trajectories = {d: {"ground truth": gt} for d in SKIPS}
    for (drive, method), errors in ERRORS.items():
        est = [gt[0]]
        for i, (t, r) in enumerate(errors):  # est_rel = gt_rel @ E: the frame's error is E
            est.append(est[-1] @ np.linalg.inv(gt[i]) @ gt[i + 1] @ pose(0, t, np.radians(r)))
        trajectories[drive][method] = np.array(est)
    rows = [{"drive": d, "skip": SKIPS[d], "method": m,
             "failures": failures(gt, trajectories[d][m], 0.5, 2.0)} for d, m in ERRORS]
    return {"trajectories": trajectories, "rows": rows, "max_t_m": 0.5, "max_r_deg": 2.0}


def recount(inp, both=False, only_t=False) -> pd.DataFrame:
    """The worked solution's table (or a slip: a frame failing only on both errors; the rotation's
    threshold not scaled)."""
    from pco.studies.learned_prior import frame_errors

    out = {}
    for drive, paths in inp["trajectories"].items():
        for method in ("kiss-icp", "kiss-icp + deeppco"):
            t, r = frame_errors(paths["ground truth"], paths[method])
            row = {}
            for label, f in {"half": 0.5, "as set": 1.0, "twice": 2.0}.items():
                over_t = t > f * inp["max_t_m"]
                over_r = r > (1.0 if only_t else f) * inp["max_r_deg"]
                row[label] = int(np.sum(over_t & over_r if both else over_t | over_r))
            out[drive, method] = row
    return pd.DataFrame(out).T.rename_axis(["drive", "method"])


def survives(inp) -> bool:
    """The worked solution's reading: the same word at every threshold."""
    from pco.studies.learned_prior import failing_skip

    counts, words = recount(inp), set()
    for label in ("half", "as set", "twice"):
        rows = [{**r, "failures": counts.loc[(r["drive"], r["method"]), label]}
                for r in inp["rows"]]
        plain, guided = (failing_skip(rows, "10", m) for m in ("kiss-icp", "kiss-icp + deeppco"))
        words.add("same" if plain == guided else "later" if guided is None or (
            plain is not None and guided > plain) else "earlier")
    return len(words) == 1


def fit_inputs() -> dict:
    """A scan of the street at the truth (with a parked car the map lacks), and two guesses."""
    from pco.geometry import inverse, transform_points

    rng = np.random.default_rng(4)
    world = street(seed=3)
    truth = pose(5.0, 0.5, 0.05)
    local = transform_points(inverse(truth), world[rng.random(len(world)) < 0.3])
    car = np.c_[rng.uniform(3, 7, 400), rng.uniform(2, 3.5, 400), rng.uniform(-1.5, 0, 400)]
    points = np.vstack([local[np.linalg.norm(local[:, :2], axis=1) < 30], car])
    points[:, :3] += rng.normal(scale=0.03, size=points[:, :3].shape)
    poses = {"truth": truth, "constant velocity": truth @ pose(0.4, 0.3, 0.0),
             "DeepPCO": truth @ pose(1.5, -0.6, np.radians(2.0))}
    return {"points": points, "local_map": world, "poses": poses, "sigma": 0.5}


def fit_table(inp, cap=True, inverse=False) -> pd.DataFrame:
    """The worked solution's table by cKDTree (or a slip: no 3 sigma cap; the inverse pose)."""
    from scipy.spatial import cKDTree

    tree, sigma, rows = cKDTree(inp["local_map"]), inp["sigma"], {}
    for name, T in inp["poses"].items():
        T = np.linalg.inv(T) if inverse else T
        r, _ = tree.query(inp["points"] @ T[:3, :3].T + T[:3, 3])
        kernel = r**2 / (sigma + r**2)
        rows[name] = {"inliers": np.mean(r <= sigma),
                      "cost": np.mean(np.where(r <= 3 * sigma, kernel, 1.0) if cap else kernel),
                      "m from the truth": np.linalg.norm(T[:3, 3] - inp["poses"]["truth"][:3, 3])}
    return pd.DataFrame(rows).T


def fit_prediction(inp):
    table = fit_table(inp).drop("truth")
    best = table["inliers"].idxmax()
    return best, bool(best == table["m from the truth"].idxmin())


CASES = {
    "07.1": ExerciseCase(
        inputs=lambda: {"scans": drive_scans(), "icp": {"voxel_size": 0.5, "max_range": 40.0,
                                                               "progress": False},
                        "max_t_m": 0.5, "max_r_deg": 2.0, "constant_velocity": 3},
        right=oracle_failures,
        wrong=[lambda inp: inp["constant_velocity"],      # the study's own run reported
               lambda inp: oracle_failures(inp) + 1],
        prediction=lambda inp: oracle_failures(inp) > 0),
    "07.2": ExerciseCase(
        inputs=lambda: {"poses": smooth_drive(), "skip": 4},
        right=lambda inp: cv_error(inp["poses"][::inp["skip"]]) / cv_error(inp["poses"]),
        wrong=[motion_ratio,                               # the motion's growth, not its change's
               lambda inp: cv_error(inp["poses"]) / cv_error(inp["poses"][::inp["skip"]])],
        prediction=growth_exponent),
    "07.3": ExerciseCase(
        inputs=threshold_inputs,
        right=recount,
        wrong=[lambda inp: recount(inp, both=True),         # 'and' for 'or'
               lambda inp: recount(inp, only_t=True)],      # the rotation's threshold not scaled
        prediction=survives),
    "07.4": ExerciseCase(
        inputs=fit_inputs,
        right=fit_table,
        wrong=[lambda inp: fit_table(inp, cap=False),       # no cap at 3 sigma
               lambda inp: fit_table(inp, inverse=True)],   # the points placed with T^-1
        prediction=fit_prediction),
}
