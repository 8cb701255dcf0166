"""Hand-made inputs for the checks of notebook 08's exercises (tests/test_exercises.py)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from helpers import ExerciseCase
from pco.config.data import SensorConfig
from pco.data.corruptions import corrupt
from pco.data.lidar import beam_elevations

METHODS = ("deeppco", "deeppco augmented", "kiss-icp")
INF = float("inf")


def row(kind, level, method, sequence, t_rel, t_err=1.0) -> dict:
    """One row of the study's table: the fields the checks read."""
    return {"kind": kind, "level": level, "method": method, "sequence": sequence,
            "t_rel_m": t_rel, "t_err_pct": t_err}


# ---------------------------------------------------------------- 08.1: fog, clean (inf) first
#: (method, sequence) -> [(t_rel, t_err) at inf, 60, 30 m]: DeepPCO's t_rel doubles at 30 m and
#: its t_err never; KISS-ICP's t_rel doubles at 60 m on 04 (and at 30 m still), its t_err at 30
FOG = {("deeppco", "04"): [(0.12, 10.0), (0.13, 11.0), (0.30, 15.0)],
       ("deeppco augmented", "04"): [(0.13, 10.0), (0.13, 10.0), (0.14, 11.0)],
       ("kiss-icp", "04"): [(0.03, 0.4), (0.07, 0.6), (0.36, 8.0)],
       ("deeppco", "10"): [(0.20, 12.0), (0.21, 25.0), (0.22, 30.0)],
       ("deeppco augmented", "10"): [(0.20, 12.0), (0.19, 12.0), (0.20, 13.0)],
       ("kiss-icp", "10"): [(0.05, 1.0), (0.06, 1.1), (0.08, 1.5)]}


def fog_inputs() -> dict:
    rows = [row(kind, 0.0, m, "04", 9.0, 9.0) for kind in ("noise",) for m in METHODS]
    for (m, s), values in FOG.items():
        rows += [row("fog", lv, m, s, a, b) for lv, (a, b) in zip((INF, 60.0, 30.0), values)]
    return {"rows": rows}


def fog_levels(inp, pick=0) -> pd.DataFrame:
    """The worked solution's table, by pandas: per metric the ``pick``-th level (0: mildest,
    -1: strongest) at which the metric is twice the drive's clean value."""
    table = pd.DataFrame(inp["rows"])
    table = table[table.kind == "fog"]
    out = {}
    for metric in ("t_rel_m", "t_err_pct"):
        t = table.pivot_table(index="level", columns=["method", "sequence"], values=metric)
        t = t.sort_index(ascending=False)                 # inf (clean), then shorter fog
        g = t / t.iloc[0]
        out[metric] = {col: ([lv for lv in g.index[1:] if g.loc[lv, col] >= 2] or [None])[pick]
                       for col in g.columns}
    return pd.DataFrame(out)


def copied_t_rel(inp):
    """The plausible mistake: t_err's levels taken to be t_rel's."""
    levels = fog_levels(inp)
    levels["t_err_pct"] = levels["t_rel_m"]
    return levels


# ---------------------------------------------------------------- 08.2: per-axis RMSE
RNG = np.random.default_rng(8)
ERRORS = {"clean": RNG.normal(0, [0.2, 0.01, 0.01], (40, 3)),
          "fewest beams": RNG.normal(0, [0.7, 0.012, 0.005], (40, 3))}


def axis_inputs() -> dict:
    rows = [row("beams", lv, "deeppco", "04", float(np.sqrt(np.mean(ERRORS[name] ** 2))))
            for lv, name in ((64, "clean"), (16, "fewest beams"))]
    rows += [row("beams", lv, "kiss-icp", "04", 0.03) for lv in (64, 16)]
    return {"rows": rows, "sequence": "04", "level": 16}


def per_axis(inp, stat=lambda e: np.sqrt(np.mean(e ** 2, axis=0)), names=("clean", "fewest beams")):
    return pd.DataFrame({name: stat(ERRORS[key]) for name, key in zip(names, ERRORS)},
                        index=["x (m)", "y (m)", "z (m)"]).T


def mean_absolute(e):
    """The plausible mistake: each axis's mean absolute error instead of its RMSE."""
    return np.mean(np.abs(e), axis=0)


# ---------------------------------------------------------------- 08.3: returns left
SENSOR = SensorConfig()


def a_scan(n=4000, seed=3) -> tuple[np.ndarray, np.ndarray]:
    """A scan whose points lie on the sensor's rings, 3-80 m away, and each point's ring."""
    rng = np.random.default_rng(seed)
    ring = rng.integers(0, SENSOR.beams, n)
    elevation = np.radians(beam_elevations(SENSOR)[ring])
    azimuth, r = rng.uniform(-np.pi, np.pi, n), rng.uniform(3, 80, n)
    xyz = np.c_[r * np.cos(elevation) * np.cos(azimuth), r * np.cos(elevation) * np.sin(azimuth),
                r * np.sin(elevation)]
    return np.c_[xyz, rng.uniform(0, 1, n)].astype(np.float32), ring


SCAN, RING = a_scan()
LEFT = {"dropout": (0.0, 0.6, 0.9), "beams": (64, 32, 16), "fog": (INF, 60.0, 30.0)}
#: KISS-ICP's t_rel per level: fog hurts it most, dropout removes the most points
ICP = {"dropout": (0.03, 0.032, 0.04), "beams": (0.03, 0.03, 0.031), "fog": (0.03, 0.04, 0.36)}


def left_inputs() -> dict:
    rows = [row(kind, lv, "kiss-icp", "04", t)
            for kind in LEFT for lv, t in zip(LEFT[kind], ICP[kind])]
    rows += [row(kind, lv, "deeppco", "04", 0.12) for kind in LEFT for lv in LEFT[kind]]
    return {"scan": SCAN, "sensor": SENSOR, "rows": rows}


def kept(inp, fog_without_attenuation=False, removed=False) -> pd.Series:
    """The worked solution's fractions: dropout and fog applied (seeded), beams by hand from the
    rings the points were put on."""
    scan, out = inp["scan"], {}
    r = np.linalg.norm(scan[:, :3], axis=1)
    for kind, levels in LEFT.items():
        for lv in levels[1:]:
            if kind == "beams":
                f = np.mean(RING % (SENSOR.beams // lv) == 0)
            elif kind == "fog" and fog_without_attenuation:
                f = np.mean(r <= lv)
            else:
                f = len(corrupt(scan, kind, lv, seed=[0, 0, 7])) / len(scan)
            out[kind, lv] = 1 - f if removed else f
    return pd.Series(out, name="fraction of points kept")


CASES = {
    "08.1": ExerciseCase(inputs=fog_inputs, right=fog_levels,
                         wrong=[copied_t_rel, lambda inp: fog_levels(inp, pick=-1)],
                         prediction=lambda inp: False),
    "08.2": ExerciseCase(inputs=axis_inputs, right=per_axis,
                         wrong=[lambda inp: per_axis(inp, stat=mean_absolute),
                                lambda inp: per_axis(inp, names=("fewest beams", "clean"))],
                         prediction=lambda inp: "x"),
    "08.3": ExerciseCase(inputs=left_inputs, right=kept,
                         wrong=[lambda inp: kept(inp, removed=True),
                                lambda inp: kept(inp, fog_without_attenuation=True)],
                         prediction=lambda inp: False),
}
