"""The exercises of notebook 01-data-conversion: each judge computes what is right from the inputs
the notebook passes it (see ``pco.exercises``).

All three read a drive's ground truth as ``poses``: its (N, 4, 4) Velodyne-frame poses, scan i in
the frame of scan 0 (``KittiOdometry.poses``); 01.2 reads the camera-frame poses as stored and
``Tr``. A yaw error turns a relative pose about its own z axis, right-multiplied, so that every
later pose swings about scan i+1 (Section 4 of the notebook: T_{i+1} = T_i T_{i,i+1}).
"""

from __future__ import annotations

import math

import numpy as np

from pco import geometry
from pco.exercises import exercise

#: 01.1: metres; an integration in float64 by any route agrees to far less
POSITION_ATOL = 1e-6
#: 01.3: relative tolerance on the end error (the 3-D distance d_i is accepted beside the ground's)
END_RTOL = 2e-3
#: the relative tolerance of a numeric prediction
PREDICTION_RTOL = 0.1
#: 01.2: the Velodyne axes, in order
AXES = ("x", "y", "z")


class About:
    """What a numeric prediction is compared with: equal to any number within ``rtol`` of
    ``value`` (``prediction == About(...)`` calls this ``__eq__``), shown as ``text``."""

    def __init__(self, value: float, text: str, rtol: float = PREDICTION_RTOL):
        self.value, self.text, self.rtol = float(value), text, rtol

    def __eq__(self, other) -> bool:
        try:
            return math.isclose(float(other), self.value, rel_tol=self.rtol)
        except (TypeError, ValueError):
            return False

    __hash__ = None

    def __str__(self) -> str:
        return self.text


def _yaw(degrees: float) -> np.ndarray:
    """The 4x4 rotation about z by ``degrees``."""
    c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    return T


def _numbers(answer) -> np.ndarray | None:
    """The answer as a float array, None when it holds anything but numbers."""
    try:
        return np.asarray(answer, dtype=float)
    except (TypeError, ValueError):
        return None


def _chord(degrees: float) -> float:
    """How far a point at 1 m from the pivot moves when turned by ``degrees``: 2 sin(a/2)."""
    return 2 * math.sin(math.radians(degrees) / 2)


def _distance_to_end(poses, i: int, flat: bool = True) -> float:
    """How far the last scan lies from scan i (in scan i's frame: on its ground plane when
    ``flat``, which is what a turn about its z axis moves, else in 3-D)."""
    t = (geometry.inverse(poses[i]) @ poses[-1])[:3, 3]
    return float(np.linalg.norm(t[:2] if flat else t))


def _drift(poses, pair: int, degrees: float, how: str = "right") -> np.ndarray:
    """The position error of every scan (m) after ``degrees`` of yaw error in relative pose
    ``pair``: right-multiplied (``how="right"``, the statement's), left-multiplied (``"left"``:
    R_z R, the translation kept) or turning the whole pair (``"whole"``: R_z T)."""
    relative = geometry.relative_poses(poses)
    bad, turn = relative.copy(), _yaw(degrees)
    if how == "right":
        bad[pair] = bad[pair] @ turn
    elif how == "left":
        bad[pair, :3, :3] = turn[:3, :3] @ bad[pair, :3, :3]
    else:
        bad[pair] = turn @ bad[pair]
    drifted = geometry.integrate(bad, start=poses[0])
    return np.linalg.norm(drifted[:, :3, 3] - poses[:, :3, 3], axis=1)


def _close(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and np.allclose(a, b, rtol=1e-6, atol=POSITION_ATOL)


def _why_one_yaw(answer, poses, pair, yaw_deg=0.5) -> str:
    d = _distance_to_end(poses, pair + 1)
    err = _drift(poses, pair, yaw_deg)[-1]
    return (f"one wrong heading at pair {pair} swings every later pose about scan {pair + 1} by "
            f"{yaw_deg:g} deg: the end, {d:.1f} m from that scan, moves by the chord "
            f"2 sin({yaw_deg:g} deg / 2) d = {100 * err:.1f} cm, and the error never fades.")


def _cm_per_metre(answer, poses, pair, yaw_deg=0.5) -> About:
    per_metre = 100 * float(np.asarray(answer, float)[-1]) / _distance_to_end(poses, pair + 1)
    return About(per_metre, f"{per_metre:.2f} cm per metre")


@exercise("01.1", "half a degree of yaw, once", why=_why_one_yaw, predicted=_cm_per_metre)
def one_yaw_error(answer, poses, pair, yaw_deg=0.5):
    """Right: the position error (m) of every scan of ``poses`` after ``yaw_deg`` of yaw error
    right-multiplied into the rotation of relative pose ``pair`` (scans pair, pair+1), integrated
    from ``poses[0]``: an array of len(poses), within 1e-6 m."""
    a = _numbers(answer)
    n = len(poses)
    if a is None:
        return f"give an array of numbers (metres), one per scan; got a {type(answer).__name__}"
    if a.ndim == 0:
        return (f"that is one number: give the error of every scan, an array of {n} (the end's "
                "error is its last entry)")
    if a.shape == (n, 3):
        return ("these look like position differences (x, y, z): the error of a scan is their "
                "length, np.linalg.norm(..., axis=1)")
    if a.shape != (n,):
        return f"one error per scan: an array of shape ({n},), got {a.shape}"
    truth = _drift(poses, pair, yaw_deg)
    if _close(a, truth):
        return None
    if _close(a, _drift(poses, pair, math.degrees(yaw_deg))):
        return (f"{yaw_deg:g} is in degrees: your drift is that of {yaw_deg:g} rad "
                f"({math.degrees(yaw_deg):.0f} deg); Rotation.from_euler(..., degrees=True)")
    if _close(a, _drift(poses, pair, yaw_deg, "whole")):
        return ("you turned the whole relative pose, R_z T, so its translation turned too and "
                f"the drive swings about scan {pair}; right-multiply its rotation, R R_z")
    if _close(a, _drift(poses, pair, yaw_deg, "left")):
        return ("you left-multiplied the rotation, R_z R: that turns it about scan "
                f"{pair}'s axes; the statement right-multiplies it, R R_z")
    for other in (pair - 1, pair + 1):
        if 0 <= other < n - 1 and _close(a, _drift(poses, other, yaw_deg)):
            return (f"your error enters at scan {other + 1}: the bad relative pose is number "
                    f"{pair} (scans {pair} and {pair + 1}), relative[{pair}]")
    if np.allclose(a, 100 * truth, rtol=1e-6, atol=100 * POSITION_ATOL):
        return "these are centimetres: give metres"
    if np.allclose(a, 0.0, atol=POSITION_ATOL):
        return ("no scan moved: turn a relative pose and integrate them again "
                "(geometry.integrate), so that the error is carried to every later scan")
    start = int(np.argmax(np.abs(a) > POSITION_ATOL))
    return (f"your error departs from 0 at scan {start} and ends at {a[-1]:.3f} m; it should "
            f"stay 0 up to scan {pair + 1} and grow after it: compare the drifted positions "
            "with poses[:, :3, 3]")


def _wrong_side(P_cam, Tr) -> np.ndarray:
    """The relative translations of the camera poses converted the wrong way, Tr P Tr^-1."""
    wrong = Tr @ np.asarray(P_cam, float) @ np.linalg.inv(Tr)
    return geometry.relative_poses(wrong)[:, :3, 3]


def _axis(mean) -> str:
    """The signed axis the mean motion runs along, e.g. "-y"."""
    a = int(np.argmax(np.abs(mean)))
    return ("-" if mean[a] < 0 else "") + AXES[a]


def _why_wrong_side(answer, P_cam, Tr) -> str:
    mean = _wrong_side(P_cam, Tr).mean(axis=0)
    share = np.abs(mean).max() / np.abs(mean).sum()
    return (f"Tr's rotation maps Velodyne axes to camera axes; applied to the camera's forward "
            f"motion (camera z) it lands on Velodyne {_axis(mean)}: {np.abs(mean).max():.2f} m "
            f"a frame, {share:.0%} of the motion. The right conversion, Tr^-1 P Tr, sends it "
            "to x.")


@exercise("01.2", "Tr on the wrong side", why=_why_wrong_side,
          predicted=lambda answer, P_cam, Tr: _axis(_wrong_side(P_cam, Tr).mean(axis=0)))
def wrong_side(answer, P_cam, Tr):
    """Right: the mean relative translation (p_x, p_y, p_z) per pair, in metres, of the camera
    poses ``P_cam`` converted the wrong way, Tr P Tr^-1 (a length-3 array), or all of them,
    (N-1, 3); within 1e-6 m."""
    a = _numbers(answer)
    if a is None:
        return f"give an array of numbers (metres); got a {type(answer).__name__}"
    every = _wrong_side(P_cam, Tr)
    if a.shape not in ((3,), every.shape):
        hint = " (a pose? take its translation, [:3, 3])" if a.shape[-2:] == (4, 4) else ""
        return (f"give the mean relative translation, 3 numbers (p_x, p_y, p_z), or all of "
                f"them, shape {every.shape}; got shape {a.shape}{hint}")

    def same(t):
        return np.allclose(a, t.mean(axis=0) if a.shape == (3,) else t, atol=POSITION_ATOL)

    if same(every):
        return None
    P = np.asarray(P_cam, float)
    right = np.linalg.inv(Tr) @ P @ Tr
    if same(geometry.relative_poses(right)[:, :3, 3]):
        return ("that is the right conversion, Tr^-1 P Tr (forward along x); the exercise "
                "puts Tr on the wrong side: Tr P Tr^-1")
    if same(geometry.relative_poses(P)[:, :3, 3]):
        return "that is the camera frame's motion (along camera z): convert it first, Tr P Tr^-1"
    wrong = Tr @ P @ np.linalg.inv(Tr)
    if same(np.diff(wrong[:, :3, 3], axis=0)):
        return ("differences of absolute positions are in scan 0's frame; the relative pose "
                "is T_i^-1 T_{i+1} (geometry.relative_poses)")
    if same(np.abs(every)):
        return "the signs are lost: average the translations themselves, not their sizes"
    return ("compare your numbers with the relative translations of Tr @ P_cam @ inv(Tr) "
            "(geometry.relative_poses(...)[:, :3, 3])")


def _ends(poses, sigma: float) -> dict:
    """01.3's candidates for the end's RMS error (m): the formula and the likely slips."""
    s = math.radians(sigma)
    n = len(poses) - 1
    d = np.array([_distance_to_end(poses, i + 1) for i in range(n)])
    d3 = np.array([_distance_to_end(poses, i + 1, flat=False) for i in range(n)])
    d_before = np.array([_distance_to_end(poses, i) for i in range(n)])
    return {"right": s * math.sqrt(np.sum(d**2)), "3-D": s * math.sqrt(np.sum(d3**2)),
            "degrees": sigma * math.sqrt(np.sum(d**2)), "linear": s * np.sum(d),
            "from scan i": s * math.sqrt(np.sum(d_before**2))}


def _growth(poses, sigma: float) -> float:
    """The exponent a of RMS(n) ~ n^a, fitted from scan 5 on to the formula's RMS error of
    every scan n: sigma sqrt(sum over i < n of d_{i,n}^2), d_{i,n} from scan i+1 to scan n."""
    P = np.asarray(poses, float)
    seen = geometry.inverse(P)[:, None] @ P[None]           # scan n in the frame of scan j
    d2 = np.sum(seen[..., :2, 3] ** 2, axis=-1)             # [j, n]
    n = np.arange(len(P))
    rms = math.radians(sigma) * np.sqrt(np.array([d2[1:m + 1, m].sum() for m in n]))
    keep = n >= 5
    return float(np.polyfit(np.log(n[keep]), np.log(rms[keep]), 1)[0])


def _why_noise(answer, poses, sigma) -> str:
    ends = _ends(poses, sigma)
    return (f"independent errors add in quadrature: pair i's error swings the rest of the drive "
            f"about scan i+1 by sigma d_i, so the end's RMS error is sigma sqrt(sum d_i^2) = "
            f"{ends['right']:.2f} m (sigma in radians); the plain sum sigma sum d_i = "
            f"{ends['linear']:.1f} m would hold only if every pair erred the same way.")


def _exponent(answer, poses, sigma) -> About:
    a = _growth(poses, sigma)
    return About(a, f"a = {a:.2f}", rtol=0.1)


@exercise("01.3", "a little noise on every pose", why=_why_noise, predicted=_exponent)
def noise_on_every_pose(answer, poses, sigma):
    """Right: the RMS position error (m) at the end of ``poses`` with independent Gaussian yaw
    noise of ``sigma`` degrees on every relative pose, to first order: sigma sqrt(sum_i d_i^2),
    sigma in radians, d_i the distance from scan i+1 to the end (on its ground plane or in 3-D);
    a float within 0.2 %."""
    a = _numbers(answer)
    if a is None or a.ndim != 0:
        shape = type(answer).__name__ if a is None else f"shape {a.shape}"
        return f"give one number, the end's RMS error in metres; got {shape}"
    a = float(a)
    ends = _ends(poses, sigma)
    if any(math.isclose(a, ends[k], rel_tol=END_RTOL) for k in ("right", "3-D")):
        return None
    if math.isclose(a, ends["degrees"], rel_tol=END_RTOL):
        return (f"sigma = {sigma:g} is in degrees: the swing of a turn is the angle in radians "
                "times the distance (np.radians)")
    if math.isclose(a, ends["linear"], rel_tol=END_RTOL):
        return ("that adds the pairs' errors: independent errors add in quadrature, "
                "sqrt(sum d_i^2), not sum d_i")
    if math.isclose(a, ends["from scan i"], rel_tol=END_RTOL):
        return ("d_i runs from scan i+1 to the end: pair i's error turns the drive about scan "
                "i+1, the first pose computed with it")
    if math.isclose(a, 100 * ends["right"], rel_tol=END_RTOL):
        return "these are centimetres: give metres"
    if abs(a / ends["right"] - 1) < 0.2:
        return ("within 20 % of the formula: a simulation's RMS? The answer is the formula "
                "sigma sqrt(sum d_i^2), which 200 noisy drives only approach")
    return ("the end's error is sigma sqrt(sum_i d_i^2), sigma in radians, d_i the distance "
            "from scan i+1 to the last scan")
