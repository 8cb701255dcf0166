"""Hand-made inputs for the checks of notebook 02's exercises (tests/test_exercises.py): a scan of
points drawn from a seeded rng over the HDL-64E's field of view, near below -6 deg of elevation
and far above it, under a skyline that leaves the top rows partly empty and with one hole in the
near returns; the right answers as the worked solutions compute them."""

from __future__ import annotations

import numpy as np

from helpers import ExerciseCase
from pco import encodings as enc

VIEW = dict(height=16, width=64, fov_up=2.0, fov_down=-24.9, max_range=40.0)
SIZES = {"64x1800": (64, 1800), "16x256": (16, 256)}


def scan(n: int = 20000, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    azimuth = rng.uniform(-np.pi, np.pi, n)
    elevation = np.radians(rng.uniform(-24.9, 2.0, n))
    skyline = np.radians(-3.0 + 4.0 * np.sin(3 * azimuth))      # buildings, open sky above them
    hole = (np.abs(azimuth - 1.8) < 0.2) & (np.abs(elevation - np.radians(-12.0)) < 0.03)
    keep = (elevation < skyline) & ~hole
    azimuth, elevation = azimuth[keep], elevation[keep]
    far = elevation > np.radians(-6.0)
    r = np.where(far, rng.uniform(25.0, 38.0, far.size), rng.uniform(3.0, 15.0, far.size))
    ground = r * np.cos(elevation)
    xyz = np.stack([ground * np.cos(azimuth), ground * np.sin(azimuth), r * np.sin(elevation)],
                   axis=1)
    return np.hstack([xyz, rng.uniform(0, 1, (len(r), 1))]).astype(np.float32)


def inputs():
    return {"points": scan(), "encoding": dict(VIEW)}


def cut_image(inp, right=True, both=True):
    p = inp["points"]
    side = p[:, 1] < 0 if right else p[:, 1] > 0
    return enc.panoramic(p[side & (p[:, 2] < 0)] if both else p, **inp["encoding"])


def steps(inp, far_only=True, swap=False):
    view = inp["encoding"]
    inverse = enc.panoramic(inp["points"], **view, normalization="inverse").astype(int)
    linear = enc.panoramic(inp["points"], **view, normalization="linear").astype(int)
    edge = (inverse[:-1] == 0) & (inverse[1:] > 0)
    if far_only:
        edge &= linear[1:] > 127
    out = {"inverse": inverse[1:][edge].mean(), "linear": linear[1:][edge].mean()}
    return {"inverse": out["linear"], "linear": out["inverse"]} if swap else out


def sizes(inp, percent=False, in_view=False):
    out = {}
    for name, (H, W) in SIZES.items():
        view = {**inp["encoding"], "height": H, "width": W}
        img, s = enc.panoramic(inp["points"], **view, return_stats=True)
        filled = np.count_nonzero(img)
        out[name] = ((100 if percent else 1) * filled / img.size,
                     s.kept + s.lost if in_view else filled)
    return out


CASES = {
    "02.1": ExerciseCase(
        inputs=inputs,
        right=cut_image,
        wrong=[lambda inp: cut_image(inp, right=False),   # y > 0: the car's left
               lambda inp: cut_image(inp, both=False)],   # no cut at all
        prediction=lambda inp: ("left", "top")),
    "02.2": ExerciseCase(
        inputs=inputs,
        right=steps,
        wrong=[lambda inp: steps(inp, swap=True),          # near-bright read as far-bright
               lambda inp: steps(inp, far_only=False)],    # every edge, near returns too
        prediction=lambda inp: "inverse"),
    "02.3": ExerciseCase(
        inputs=inputs,
        right=sizes,
        wrong=[lambda inp: sizes(inp, percent=True),       # coverage in percent
               lambda inp: sizes(inp, in_view=True)],      # points in view, not points kept
        prediction=lambda inp: ("16x256", "64x1800")),
}
