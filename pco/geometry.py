"""SE(3) for odometry: inverse, composition, relative poses, 6-DoF vectors.

Poses are 4x4 float64 homogeneous matrices in the Velodyne frame (x forward,
y left, z up). A trajectory is an (N, 4, 4) array of poses of the sensor in the
frame of its first scan.

The relative pose between consecutive scans is ``inv(T_i) @ T_{i+1}``: the pose
of scan i+1 seen from scan i. ``integrate`` chains relative poses back into a
trajectory and is the exact inverse of ``relative_poses``.

The network's target (Section IV-B, Eq. (5)) is ``v = [p, q]``: the translation
``p = [p_x, p_y, p_z]`` and the orientation ``q`` as Euler angles. The convention,
fixed here once for the whole suite:

    q = Rotation.from_matrix(R).as_euler("xyz")   # radians
    R = Rz(q[2]) @ Ry(q[1]) @ Rx(q[0])              # extrinsic x, then y, then z

so that in the Velodyne frame ``q = [roll, pitch, yaw]``. The paper prefers
Euler angles to quaternions because a quaternion carries a unit-norm
constraint that the regression would have to learn (Section IV-B).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

#: scipy's name of the Euler convention used everywhere in pco
EULER = "xyz"


def _check(poses: np.ndarray, name: str = "poses") -> np.ndarray:
    poses = np.asarray(poses, dtype=np.float64)
    if poses.shape[-2:] != (4, 4):
        raise ValueError(f"{name}: expected (..., 4, 4) homogeneous matrices, got {poses.shape}")
    return poses


def inverse(T: np.ndarray) -> np.ndarray:
    """Inverse of one or many rigid transforms, using R^T instead of a general inverse."""
    T = _check(T, "T")
    R, t = T[..., :3, :3], T[..., :3, 3:]
    out = np.zeros_like(T)
    Rt = np.swapaxes(R, -1, -2)
    out[..., :3, :3] = Rt
    out[..., :3, 3:] = -Rt @ t
    out[..., 3, 3] = 1.0
    return out


def compose(*transforms: np.ndarray) -> np.ndarray:
    """T_1 @ T_2 @ ... (broadcasting over leading axes)."""
    out = _check(transforms[0], "T")
    for T in transforms[1:]:
        out = out @ _check(T, "T")
    return out


def relative_poses(poses: np.ndarray) -> np.ndarray:
    """(N, 4, 4) absolute poses -> (N-1, 4, 4) relative poses ``inv(T_i) @ T_{i+1}``."""
    poses = _check(poses)
    if poses.ndim != 3 or len(poses) < 2:
        raise ValueError(f"poses: need at least two (N, 4, 4) poses, got shape {poses.shape}")
    return inverse(poses[:-1]) @ poses[1:]


def integrate(relative: np.ndarray, start: np.ndarray | None = None) -> np.ndarray:
    """(N-1, 4, 4) relative poses -> (N, 4, 4) trajectory starting at ``start`` (default I).

    ``T_{i+1} = T_i @ rel_i``: the dead-reckoning the paper uses to turn its
    per-pair predictions into a trajectory (Fig. 1).
    """
    relative = _check(relative, "relative")
    if relative.ndim != 3:
        raise ValueError(f"relative: expected (N, 4, 4), got {relative.shape}")
    out = np.empty((len(relative) + 1, 4, 4))
    out[0] = np.eye(4) if start is None else _check(start, "start")
    for i, rel in enumerate(relative):
        out[i + 1] = out[i] @ rel
    return out


def to_6dof(T: np.ndarray) -> np.ndarray:
    """(..., 4, 4) -> (..., 6) ``[tx, ty, tz, euler_x, euler_y, euler_z]`` (radians)."""
    T = _check(T, "T")
    flat = T.reshape(-1, 4, 4)
    euler = Rotation.from_matrix(flat[:, :3, :3]).as_euler(EULER)
    return np.concatenate([flat[:, :3, 3], euler], axis=1).reshape(T.shape[:-2] + (6,))


def from_6dof(v: np.ndarray) -> np.ndarray:
    """(..., 6) ``[t, euler]`` -> (..., 4, 4); the inverse of ``to_6dof``."""
    v = np.asarray(v, dtype=np.float64)
    if v.shape[-1] != 6:
        raise ValueError(f"v: expected (..., 6) [tx, ty, tz, ex, ey, ez], got {v.shape}")
    flat = v.reshape(-1, 6)
    out = np.tile(np.eye(4), (len(flat), 1, 1))
    out[:, :3, :3] = Rotation.from_euler(EULER, flat[:, 3:]).as_matrix()
    out[:, :3, 3] = flat[:, :3]
    return out.reshape(v.shape[:-1] + (4, 4))


def rotation_angle(T: np.ndarray) -> np.ndarray:
    """Angle (rad) of the rotation part, from the trace (the KITTI devkit's formula)."""
    T = _check(T, "T")
    trace = np.trace(T[..., :3, :3], axis1=-2, axis2=-1)
    return np.arccos(np.clip((trace - 1.0) / 2.0, -1.0, 1.0))


def path_lengths(poses: np.ndarray) -> np.ndarray:
    """Cumulative distance travelled at each pose (m); ``[-1]`` is the trajectory length."""
    poses = _check(poses)
    steps = np.linalg.norm(np.diff(poses[:, :3, 3], axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(steps)])


def transform_points(T: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Apply a 4x4 transform to (N, 3+) points; extra columns (reflectance) pass through."""
    T = _check(T, "T")
    out = np.array(points, copy=True)
    out[:, :3] = points[:, :3] @ T[:3, :3].T + T[:3, 3]
    return out
