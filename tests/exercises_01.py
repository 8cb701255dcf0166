"""Hand-made inputs for the checks of notebook 01's exercises (tests/test_exercises.py): a drive of
40 scans built from a seeded rng (about 1.4 m a frame, a slow turn, a little roll and pitch) and
a KITTI-like Tr; the right answers computed by hand, with numpy's inverse and scipy's rotations."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from helpers import ExerciseCase

#: camera axes in Velodyne coordinates, as KITTI's Tr has them: z forward, x right, y down
TR = np.array([[0.0, -1.0, 0.0, -0.003],
               [0.0, 0.0, -1.0, -0.075],
               [1.0, 0.0, 0.0, -0.27],
               [0.0, 0.0, 0.0, 1.0]])


def drive(n: int = 40, seed: int = 0) -> np.ndarray:
    """(n, 4, 4) Velodyne-frame poses: steps of ~1.4 m forward, a slow yaw, small roll/pitch."""
    rng = np.random.default_rng(seed)
    poses = [np.eye(4)]
    for _ in range(n - 1):
        step = np.eye(4)
        angles = [rng.normal(0, 0.05), rng.normal(0, 0.05), 0.3 + rng.normal(0, 0.1)]
        step[:3, :3] = Rotation.from_euler("xyz", angles, degrees=True).as_matrix()
        step[:3, 3] = [1.4 + rng.normal(0, 0.02), rng.normal(0, 0.01), rng.normal(0, 0.01)]
        poses.append(poses[-1] @ step)
    return np.array(poses)


def relatives(poses):
    return [np.linalg.inv(a) @ b for a, b in zip(poses[:-1], poses[1:])]


def chain(start, rel):
    out = [start]
    for r in rel:
        out.append(out[-1] @ r)
    return np.array(out)


def yaw_drift(inp, degrees=0.5, pair=None):
    """The position error of every scan after ``degrees`` of yaw, right-multiplied into ``pair``."""
    poses = inp["poses"]
    pair = inp["pair"] if pair is None else pair
    rel = relatives(poses)
    rel[pair] = rel[pair].copy()
    turn = Rotation.from_euler("z", degrees, degrees=True).as_matrix()
    rel[pair][:3, :3] = rel[pair][:3, :3] @ turn
    return np.linalg.norm(chain(poses[0], rel)[:, :3, 3] - poses[:, :3, 3], axis=1)


def mean_motion(poses):
    return np.mean([r[:3, 3] for r in relatives(poses)], axis=0)


def camera_inputs():
    return {"P_cam": np.array([TR @ T @ np.linalg.inv(TR) for T in drive()]), "Tr": TR}


def distances(poses, offset=1):
    """From scan i + offset to the end, on that scan's ground plane, for every pair i."""
    return np.array([np.linalg.norm((np.linalg.inv(poses[i + offset]) @ poses[-1])[:2, 3])
                     for i in range(len(poses) - 1)])


def end_error(inp, radians=True, quadrature=True):
    d = distances(inp["poses"])
    s = np.radians(inp["sigma"]) if radians else inp["sigma"]
    return s * (np.sqrt(np.sum(d**2)) if quadrature else np.sum(d))


CASES = {
    "01.1": ExerciseCase(
        inputs=lambda: {"poses": drive(), "pair": 9},
        right=yaw_drift,
        wrong=[lambda inp: yaw_drift(inp, degrees=np.degrees(0.5)),   # 0.5 rad, not 0.5 deg
               lambda inp: yaw_drift(inp, pair=inp["pair"] + 1)],     # the next pair
        prediction=lambda inp: 0.87),
    "01.2": ExerciseCase(
        inputs=camera_inputs,
        right=lambda inp: mean_motion([inp["Tr"] @ P @ np.linalg.inv(inp["Tr"])
                                       for P in inp["P_cam"]]),
        wrong=[lambda inp: mean_motion([np.linalg.inv(inp["Tr"]) @ P @ inp["Tr"]   # the right one
                                        for P in inp["P_cam"]]),
               lambda inp: mean_motion(inp["P_cam"])],                             # camera frame
        prediction=lambda inp: "-y"),
    "01.3": ExerciseCase(
        inputs=lambda: {"poses": drive(), "sigma": 0.1},
        right=end_error,
        wrong=[lambda inp: end_error(inp, radians=False),      # sigma left in degrees
               lambda inp: end_error(inp, quadrature=False)],  # errors added, not in quadrature
        prediction=lambda inp: 1.5),
}
