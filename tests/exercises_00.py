"""Hand-made inputs for the checks of notebook 00's exercises (tests/test_exercises.py)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from helpers import ExerciseCase

CELLS = [(s, m) for s in ("04", "10") for m in ("t_rel_m", "r_rel_deg")]


def row(t04, r04, t10, r10) -> dict:
    """One model's row of a paper table, as ``pco.results.paper`` holds it."""
    return {"04": {"t_rel_m": t04, "r_rel_deg": r04}, "10": {"t_rel_m": t10, "r_rel_deg": r10}}


def tables() -> dict:
    """A Table I DeepPCO row close to, but not equal to, Table III's two-branch row, which is
    Eq. (5) of Table II's means (translation's t_rel, FlowNet's r_rel)."""
    translation, flownet = row(0.0311, 0.0520, 0.0272, 0.0810), row(0.0450, 0.0350, 0.0401, 0.0702)
    return {"table_i": row(0.0298, 0.0342, 0.0265, 0.0700),
            "table_ii": {"translation_subnet": translation, "flownet_subnet": flownet},
            "table_iii": row(0.0311, 0.0350, 0.0272, 0.0702)}


def sources(inp) -> dict:
    """The worked solution: each cell's source is the candidate that prints its number."""
    candidates = {"table_i": inp["table_i"], **inp["table_ii"]}
    return {(s, m): next(name for name, r in candidates.items()
                         if np.isclose(r[s][m], inp["table_iii"][s][m], atol=5e-5, rtol=0))
            for s, m in CELLS}


def balance(inp) -> pd.DataFrame:
    """The worked solution: per drive, k = t^2 / r^2 with r in radians (deg reading) or r taken
    as radians (rad reading)."""
    t = pd.Series({s: v["t_rel_m"] for s, v in inp["table_i"].items()})
    r = pd.Series({s: v["r_rel_deg"] for s, v in inp["table_i"].items()})
    return pd.DataFrame({"deg": t**2 / np.deg2rad(r) ** 2, "rad": t**2 / r**2})


CASES = {
    "00.1": ExerciseCase(
        inputs=tables,
        right=sources,
        # the plausible mistake: Table III's row is Table I's DeepPCO repeated
        wrong=[lambda inp: dict.fromkeys(CELLS, "table_i"),
               # Eq. (5) with the sub-networks swapped
               lambda inp: {(s, m): "flownet_subnet" if m == "t_rel_m" else "translation_subnet"
                            for s, m in CELLS}],
        prediction=lambda inp: "Table II"),
    "00.2": ExerciseCase(
        inputs=lambda: {"table_i": row(0.0263, 0.0305, 0.0247, 0.0659), "k": 100.0},
        right=balance,
        # the plausible mistake: Table I's degrees put in as they are, not converted to radians
        wrong=[lambda inp: balance(inp).assign(deg=balance(inp)["rad"]),
               # 1/k: r^2 / t^2
               lambda inp: 1 / balance(inp)],
        prediction=lambda inp: "smaller"),
}
