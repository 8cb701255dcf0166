"""The exercises of notebook 00-index: each judge computes what is right from the inputs the
notebook passes it (see ``pco.exercises``).

Both read the paper's tables as ``pco.results.paper`` holds them: a model's row is
``{"04": {"t_rel_m": .., "r_rel_deg": ..}, "10": {...}}``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping

from pco.exercises import exercise

#: Table I-III's four cells: (test drive, metric)
CELLS = tuple((s, m) for s in ("04", "10") for m in ("t_rel_m", "r_rel_deg"))
#: where a number of Table III can come from: Table I's DeepPCO or a sub-network of Table II
SOURCES = ("table_i", "translation_subnet", "flownet_subnet")
#: the paper prints four decimals: two printed numbers are the same below half a unit of the last
PRINTED = 5e-5
#: 00.2: relative tolerance on a balancing k (a hand-typed pi/180 is good to far less)
K_RTOL = 5e-3


def _cell(cell) -> str:
    s, m = cell
    return f"{'t_rel' if m == 't_rel_m' else 'r_rel'} on {s}"


def _value(row, cell) -> float:
    s, m = cell
    return float(row[s][m])


def _sources(table_i, table_ii, table_iii) -> dict:
    """Each cell of Table III's row -> the set of candidates printing the same number."""
    candidates = {"table_i": table_i, "translation_subnet": table_ii["translation_subnet"],
                  "flownet_subnet": table_ii["flownet_subnet"]}
    return {cell: {name for name, row in candidates.items()
                   if abs(_value(row, cell) - _value(table_iii, cell)) < PRINTED}
            for cell in CELLS}


def _as_dict(answer):
    """A dict or a pandas Series/DataFrame as a plain dict (None for anything else)."""
    if hasattr(answer, "to_dict") and not isinstance(answer, Mapping):
        try:
            answer = answer.to_dict("index") if hasattr(answer, "columns") else answer.to_dict()
        except (TypeError, ValueError):
            return None
    return dict(answer) if isinstance(answer, Mapping) else None


def _row_source(table_i, table_ii, table_iii) -> str:
    truth = _sources(table_i, table_ii, table_iii)
    if all(found & {"translation_subnet", "flownet_subnet"} for found in truth.values()):
        return "Table II"
    if all("table_i" in found for found in truth.values()):
        return "Table I"
    return "neither"


def _why_row(answer, table_i, table_ii, table_iii) -> str:
    cell = CELLS[0]
    return (f"Table III's two-branch row is Eq. (5) applied to Table II's five-run means: its "
            "t_rel from the Translation sub-network's mean, its r_rel from the FlowNet "
            f"sub-network's (t_rel on 04: Table III {_value(table_iii, cell):.4f} m, the "
            f"Translation sub-network's mean {_value(table_ii['translation_subnet'], cell):.4f}"
            " m), not a DeepPCO trained and tested once (Table I's DeepPCO: "
            f"{_value(table_i, cell):.4f} m).")


@exercise("00.1", "where does Table III's two-branch row come from?", why=_why_row,
          predicted=lambda answer, **inputs: _row_source(**inputs))
def table_iii_source(answer, table_i, table_ii, table_iii):
    """Right: for each of Table III's four cells (drive, metric), the candidate printing the
    same number to the paper's four decimals: "table_i" (Table I's DeepPCO),
    "translation_subnet" or "flownet_subnet" (Table II's means); None where none does."""
    given = _as_dict(answer)
    if given is None:
        return ("give a dict (or a pandas Series) from each cell (drive, metric), e.g. "
                "('04', 't_rel_m'), to the name of the row printing its number: 'table_i', "
                f"'translation_subnet' or 'flownet_subnet'; got a {type(answer).__name__}")
    missing = [c for c in CELLS if c not in given]
    if missing:
        return (f"the keys are the four cells as (drive, metric) tuples, {list(CELLS)}; "
                f"missing: {missing}")
    truth = _sources(table_i, table_ii, table_iii)
    for cell in CELLS:
        said = given[cell]
        said = said.strip().lower() if isinstance(said, str) else said
        if said is not None and said not in SOURCES:
            return (f"{_cell(cell)}: {given[cell]!r} names no row; use 'table_i', "
                    "'translation_subnet', 'flownet_subnet' (or None for none of them)")
        if (said in truth[cell]) or (said is None and not truth[cell]):
            continue
        shown = _value(table_iii, cell)
        if said is None:
            return (f"{_cell(cell)}: Table III prints {shown:.4f}; one of the three rows prints "
                    "the same number: compare all four decimals")
        printed = _value(table_i if said == "table_i" else table_ii[said], cell)
        if said == "table_i":
            return (f"{_cell(cell)}: Table I's DeepPCO prints {printed:.4f}, Table III "
                    f"{shown:.4f}: close, but not the same number; look at Table II's means")
        if truth[cell] & {"translation_subnet", "flownet_subnet"}:
            return (f"{_cell(cell)}: {said}'s mean prints {printed:.4f}, Table III {shown:.4f}: "
                    "it is the other sub-network's (Eq. (5) takes p from the Translation "
                    "sub-network and q from the FlowNet one)")
        return (f"{_cell(cell)}: {said}'s mean prints {printed:.4f}, Table III {shown:.4f}; "
                "which row prints Table III's number?")
    return None


def _drive(key) -> str:
    """'04', 4, 'seq 04' -> '04'."""
    digits = re.sub(r"\D", "", str(key))
    return digits.zfill(2) if digits else str(key)


def _balancing(table_i) -> dict:
    """drive -> {"deg": k, "rad": k}: the k making Eq. (6)'s two terms equal, t_rel^2 = k r_rel^2,
    with Table I's r_rel read in degrees (converted to radians) or read as radians."""
    return {s: {"deg": m["t_rel_m"] ** 2 / math.radians(m["r_rel_deg"]) ** 2,
                "rad": m["t_rel_m"] ** 2 / m["r_rel_deg"] ** 2} for s, m in table_i.items()}


def _close(a: float, b: float) -> bool:
    return math.isclose(a, b, rel_tol=K_RTOL)


def _term_order(table_i, k) -> str:
    """Is Eq. (6)'s orientation term k r_rel^2 (r_rel in radians, read as degrees) smaller or
    larger than t_rel^2 on every drive?"""
    smaller = [k * math.radians(m["r_rel_deg"]) ** 2 < m["t_rel_m"] ** 2 for m in table_i.values()]
    return "smaller" if all(smaller) else "larger" if not any(smaller) else "mixed"


def _why_balance(answer, table_i, k) -> str:
    want = _balancing(table_i)
    drives = sorted(want)
    deg = ", ".join(f"{want[s]['deg']:.0f} on {s}" for s in drives)
    rad = ", ".join(f"{want[s]['rad']:.2g} on {s}" for s in drives)
    near = [reading for reading in ("deg", "rad")
            if all(0.5 <= want[s][reading] / k <= 2 for s in drives)]
    verdict = (f"k = {k:g} balances neither reading to within a factor 2" if not near else
               f"k = {k:g} balances them to within a factor 2 reading r_rel in "
               f"{' and '.join('degrees' if r == 'deg' else 'radians' for r in near)}")
    return (f"Equal terms, t_rel^2 = k r_rel^2 with r_rel in radians, need k = {deg} reading "
            f"Table I's r_rel in degrees, and k = {rad} reading it as radians: {verdict}.")


@exercise("00.2", "does k = 100 balance Eq. (6) at the paper's errors?", why=_why_balance,
          predicted=lambda answer, table_i, k: _term_order(table_i, k))
def balancing_k(answer, table_i, k):
    """Right: per test drive, the k of Eq. (6) making t_rel^2 equal k r_rel^2 at DeepPCO's Table I
    errors, r_rel in radians: "deg" reads Table I's r_rel as degrees (k = t^2 / radians(r)^2),
    "rad" as radians (k = t^2 / r^2); within 0.5 %. A dict drive -> {"deg", "rad"} or a
    DataFrame indexed by drive with those columns."""
    given = _as_dict(answer)
    if given is None:
        return ("give a pandas DataFrame indexed by drive ('04', '10') with columns 'deg' and "
                f"'rad' (or the same as a nested dict); got a {type(answer).__name__}")
    given = {_drive(s): row for s, row in given.items()}
    want = _balancing(table_i)
    if sorted(given) != sorted(want):
        return f"one row per test drive, {sorted(want)}; got {sorted(given)}"
    for s, target in want.items():
        row = _as_dict(given[s])
        if row is None or sorted(row) != ["deg", "rad"]:
            keys = sorted(row) if row is not None else type(given[s]).__name__
            return f"drive {s}: give the two readings as 'deg' and 'rad'; got {keys}"
        try:
            got = {r: float(row[r]) for r in ("deg", "rad")}
        except (TypeError, ValueError):
            return f"drive {s}: 'deg' and 'rad' are numbers (a weight k, no unit)"
        t, r = table_i[s]["t_rel_m"], table_i[s]["r_rel_deg"]
        for reading in ("deg", "rad"):
            if _close(got[reading], target[reading]):
                continue
            other = "rad" if reading == "deg" else "deg"
            if _close(got[reading], target[other]):
                if reading == "deg":
                    return (f"drive {s}: under the degrees reading convert r_rel to radians "
                            "first (the loss works in radians; r_rad = r_deg * pi / 180)")
                return (f"drive {s}: under the radians reading Table I's number is already in "
                        "radians: do not convert it")
            if reading == "deg" and _close(got[reading], t**2 / math.degrees(r) ** 2):
                return (f"drive {s}: the conversion goes the other way: radians = degrees * pi "
                        "/ 180")
            if got[reading] > 0 and _close(1 / got[reading], target[reading]):
                return (f"drive {s}, {reading}: that is 1/k: the orientation term is k r_rel^2, "
                        "so equal terms need k = t_rel^2 / r_rel^2")
            if got[reading] > 0 and _close(got[reading] ** 2, target[reading]):
                return (f"drive {s}, {reading}: Eq. (6) squares both errors: k = t_rel^2 / "
                        "r_rel^2, not t_rel / r_rel")
            return (f"drive {s}, {reading}: {got[reading]:.4g} is not the k making t_rel^2 "
                    "equal k r_rel^2 (r_rel in radians)")
    return None
