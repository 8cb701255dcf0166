"""The exercises of notebook 08-robustness: each judge computes what is right from the inputs the
notebook passes it (see ``pco.exercises``).

* 08.1 takes ``rows``, the study's table (``pco.studies.robustness.study``: one dict per kind,
  level, method and drive with ``t_rel_m`` and ``t_err_pct``), and judges the mildest fog level
  at which each metric of each method reaches twice its clean value on each drive.
* 08.2 takes the same ``rows``, the ``sequence`` and the fewest-beams ``level``, and judges
  DeepPCO's per-axis translation RMSE, clean and with the fewest beams, against the t_rel the
  study stored: the three axes' quadratic mean is Table I's t_rel (it cannot tell the axes
  apart; the prediction names the one that grows most).
* 08.3 takes the raw ``scan`` (N x 4), the ``sensor`` (its rings) and ``rows``, and judges the
  fraction of returns each level of dropout, beams and fog keeps: dropout and fog against
  their formulas within binomial noise, fewer beams exactly (whole rings).
"""

from __future__ import annotations

import math

import numpy as np

from pco.exercises import exercise

#: a method "breaks" where its metric on a drive is twice its clean value on that drive
FACTOR = 2.0
#: the two readings of exercise 08.1, and the names a student may give them
METRICS = {"t_rel_m": "t_rel_m", "t_rel": "t_rel_m", "t_rel (m)": "t_rel_m",
           "t_err_pct": "t_err_pct", "t_err": "t_err_pct", "t_err (%)": "t_err_pct"}
#: the corruptions that remove returns (exercise 08.3)
REMOVING = ("dropout", "beams", "fog")
AXES = ("x", "y", "z")


def _study():
    from pco.studies import robustness

    return robustness


def _is_never(value) -> bool:
    if value is None or (isinstance(value, str) and value.strip().lower() == "never"):
        return True
    try:
        return math.isnan(float(value))
    except (TypeError, ValueError):
        return False


def _level(value):
    """A level as a float, None for "never", or a str naming what it is instead."""
    if _is_never(value):
        return None
    try:
        return float(value)
    except (TypeError, ValueError):
        return f"{value!r} is not a level"


def _same_level(a, b) -> bool:
    return (a is None and b is None) or (a is not None and b is not None and np.isclose(a, b))


def _metric(rows, kind, method, sequence, level, metric):
    values = [r[metric] for r in rows if r["kind"] == kind and r["method"] == method
              and r["sequence"] == sequence and np.isclose(float(r["level"]), float(level))]
    return float(np.mean(values)) if values else None


def _pairs(rows, kind):
    """(method, sequence) of every curve of ``kind`` in the rows, in the rows' order."""
    return list(dict.fromkeys((r["method"], r["sequence"]) for r in rows if r["kind"] == kind))


def _growths(rows, kind, metric) -> dict:
    """(method, sequence) -> [(level, metric over the same drive's clean value)], clean first."""
    order = _study().ordered_levels(rows, kind)
    out = {}
    for m, s in _pairs(rows, kind):
        clean = _metric(rows, kind, m, s, order[0], metric)
        out[m, s] = [(lv, _metric(rows, kind, m, s, lv, metric) / clean) for lv in order]
    return out


# ---------------- 08.1 the error of a step, or the drift of a stretch?

FOG_FORM = ("give a dict {metric: {(method, sequence): level}} for the metrics 't_rel_m' and "
            "'t_err_pct', or a DataFrame indexed by (method, sequence) with those two columns; "
            "each value the mildest fog level (m) at which the metric is twice its clean value "
            "on that drive, None (or NaN, 'never') where it never is")


def _breaks(rows, kind="fog") -> dict:
    """metric -> (method, sequence) -> the mildest level at FACTOR x clean, or None."""
    return {metric: {key: next((lv for lv, g in curve[1:] if g >= FACTOR), None)
                     for key, curve in _growths(rows, kind, metric).items()}
            for metric in ("t_rel_m", "t_err_pct")}


def _fog_answer(answer):
    """The answer as {metric: {(method, sequence): level or None}}, or a hint."""
    import pandas as pd

    if isinstance(answer, pd.DataFrame):
        answer = answer.to_dict()
    if not isinstance(answer, dict):
        return f"the answer is a {type(answer).__name__}; {FOG_FORM}"
    out = {}
    for name, found in answer.items():
        if name not in METRICS:
            return f"{name!r} is not one of the two metrics; {FOG_FORM}"
        if isinstance(found, pd.Series):
            found = found.to_dict()
        if not isinstance(found, dict):
            return f"{name!r} holds a {type(found).__name__}, not a dict; {FOG_FORM}"
        levels = {}
        for key, value in found.items():
            lv = _level(value)
            if isinstance(lv, str):
                return f"{name!r} at {key!r}: {lv}; {FOG_FORM}"
            levels[tuple(key) if isinstance(key, (tuple, list)) else key] = lv
        out[METRICS[name]] = levels
    return out


@exercise("08.1", "the error of a step, or the drift of a stretch?",
          why=lambda answer, rows: _fog_why(rows),
          predicted=lambda answer, rows: _fog_agree(rows))
def step_or_stretch(answer, rows):
    """The mildest fog level at which t_rel (Table I's per-frame RMSE) and t_err (the KITTI
    devkit's drift over segments) each reach twice the same drive's clean value, per method and
    drive, read from the study's rows; levels must be the study's exactly."""
    got = _fog_answer(answer)
    if isinstance(got, str):
        return got
    right = _breaks(rows)
    missing = [m for m in right if m not in got]
    if missing:
        return f"no levels for {', '.join(missing)}; {FOG_FORM}"
    for metric, found in right.items():
        if set(got[metric]) != set(found):
            return (f"{metric}: the keys should be the study's (method, sequence) pairs "
                    f"{sorted(found)}, yours are {sorted(got[metric], key=str)}")
    curves = {m: _growths(rows, "fog", m) for m in right}
    for metric, found in right.items():
        for key, lv in found.items():
            mine = got[metric][key]
            if _same_level(mine, lv):
                continue
            over = [lv2 for lv2, g in curves[metric][key][1:] if g >= FACTOR]
            if over and mine is not None and np.isclose(mine, over[-1]):
                return (f"{metric} of {key}: {mine:g} m is the strongest level at {FACTOR:g}x or "
                        "more; the question asks the mildest, the first from clean toward the "
                        "shortest fog")
            other = "t_rel_m" if metric == "t_err_pct" else "t_err_pct"
            if _same_level(mine, right[other][key]):
                return (f"{metric} of {key}: your level is {other}'s; each metric has its own "
                        f"growth: divide {metric} at every level by its own clean value")
            shown = ", ".join(f"{lv2:g} m: x{g:.2f}" for lv2, g in curves[metric][key])
            return (f"{metric} of {key}: you give {'never' if mine is None else f'{mine:g} m'}; "
                    f"compare each level's value with the clean one on the same drive ({shown})")
    return None


def _fog_agree(rows) -> bool:
    right = _breaks(rows)
    return all(_same_level(lv, right["t_err_pct"][key]) for key, lv in right["t_rel_m"].items())


def _fog_why(rows) -> str:
    right = _breaks(rows)
    shown = lambda lv: "never" if lv is None else f"{lv:g} m"  # noqa: E731
    differ = [f"{m} on {s} (t_rel {shown(lv)}, t_err {shown(right['t_err_pct'][m, s])})"
              for (m, s), lv in right["t_rel_m"].items()
              if not _same_level(lv, right["t_err_pct"][m, s])]
    return ("Each metric is read against its own clean value on the same drive: "
            + ("the two agree for every method and drive." if not differ else
               "they differ for " + "; ".join(differ) + ".")
            + " A random step error partly cancels over a segment, a biased one adds up.")


# ---------------- 08.2 which axis suffers?

AXIS_FORM = ("give a pandas DataFrame with the rows 'clean' and 'fewest beams' and the columns "
             "x, y, z (m; names like 'x (m)' are fine): DeepPCO's RMSE of each axis of the "
             "predicted minus the true relative translation over the study's frames, or a dict "
             "{'clean': [x, y, z], 'fewest beams': [x, y, z]}")
ROWS = ("clean", "fewest beams")


def _axes_answer(answer):
    """{'clean': array(3), 'fewest beams': array(3)}, or a hint."""
    import pandas as pd

    if isinstance(answer, dict):
        answer = {str(k): v for k, v in answer.items()}
        if set(answer) != set(ROWS):
            return f"the dict's keys are {sorted(answer)}; {AXIS_FORM}"
        try:
            out = {k: np.asarray(v, dtype=float).reshape(-1) for k, v in answer.items()}
        except (TypeError, ValueError):
            return f"a value is not three numbers; {AXIS_FORM}"
    elif isinstance(answer, pd.DataFrame):
        columns = {str(c).strip()[:1].lower(): c for c in answer.columns}
        if set(answer.index) != set(ROWS) or set(columns) != set(AXES) or answer.shape[1] != 3:
            return (f"the DataFrame has rows {list(answer.index)} and columns "
                    f"{list(answer.columns)}; {AXIS_FORM}")
        try:
            out = {k: answer.loc[k, [columns[a] for a in AXES]].to_numpy(float) for k in ROWS}
        except (TypeError, ValueError):
            return f"a value is not a number; {AXIS_FORM}"
    else:
        return f"the answer is a {type(answer).__name__}; {AXIS_FORM}"
    if any(v.shape != (3,) or not np.all(np.isfinite(v)) or np.any(v < 0) for v in out.values()):
        return f"each row should be three finite RMSEs (m, >= 0); {AXIS_FORM}"
    return out


def _stored(rows, sequence, level) -> dict:
    """The study's DeepPCO t_rel on ``sequence``: clean and at ``level`` rings."""
    clean = _study().CLEAN["beams"]
    return {"clean": _metric(rows, "beams", "deeppco", sequence, clean, "t_rel_m"),
            "fewest beams": _metric(rows, "beams", "deeppco", sequence, level, "t_rel_m")}


@exercise("08.2", "which axis suffers?",
          why=lambda answer, rows, sequence, level: _axes_why(answer, rows, sequence, level),
          predicted=lambda answer, rows, sequence, level: _grown(_axes_answer(answer)))
def which_axis(answer, rows, sequence, level):
    """DeepPCO's per-axis translation RMSE on ``sequence``, clean and with ``level`` rings: t_rel
    is the RMSE over frames and axes (Table I), so the three axes' quadratic mean must give
    the t_rel the study stored for that drive and level (rtol 1e-3)."""
    got = _axes_answer(answer)
    if isinstance(got, str):
        return got
    stored = _stored(rows, sequence, level)
    if None in stored.values():
        return f"the study's rows hold no DeepPCO t_rel of beams on {sequence} at {level:g} rings"
    mean = {k: float(np.sqrt(np.mean(v ** 2))) for k, v in got.items()}
    if all(np.isclose(mean[k], stored[k], rtol=1e-3) for k in ROWS):
        if any(np.allclose(v, v[0], rtol=1e-6) for v in got.values()):
            return ("the three axes are equal: that is the RMSE over frames and axes at once; "
                    "take each axis's own, np.sqrt(np.mean(e ** 2, axis=0))")
        return None
    if all(np.isclose(mean[a], stored[b], rtol=1e-3) for a, b in zip(ROWS, ROWS[::-1])):
        return "the rows are swapped: 'clean' is the prediction without a corruption"
    return (f"the quadratic mean of your three axes, sqrt((x^2 + y^2 + z^2) / 3), is "
            f"{mean['clean']:.4f} m clean and {mean['fewest beams']:.4f} m with {level:g} rings; "
            f"the study's t_rel on {sequence} is {stored['clean']:.4f} and "
            f"{stored['fewest beams']:.4f} m. Each axis's RMSE is over the frames the study "
            "scores (robustness.frame_count), of the predicted minus the true relative "
            "translation (not the mean absolute error)")


def _grown(got) -> str:
    if isinstance(got, str):
        return "?"
    return AXES[int(np.argmax(got["fewest beams"] - got["clean"]))]


def _axes_why(answer, rows, sequence, level) -> str:
    got, stored = _axes_answer(answer), _stored(rows, sequence, level)
    a = AXES.index(_grown(got))
    return (f"The three axes' quadratic mean is the study's t_rel on {sequence} "
            f"({stored['clean']:.3f} m clean, {stored['fewest beams']:.3f} m with {level:g} "
            f"rings); {AXES[a]} grows most ({got['clean'][a]:.3f} -> "
            f"{got['fewest beams'][a]:.3f} m).")


# ---------------- 08.3 how many returns does each level leave?

LEFT_FORM = ("give a pandas Series (or a dict) indexed by (kind, level), for every level of "
             "dropout, beams and fog the study has (not the clean one), each value the fraction "
             "of the scan's returns that level keeps (0-1)")


def _left_answer(answer):
    """{(kind, level): fraction}, or a hint."""
    import pandas as pd

    if isinstance(answer, pd.DataFrame) and answer.shape[1] == 1:
        answer = answer.iloc[:, 0]
    if isinstance(answer, pd.Series):
        answer = answer.to_dict()
    if not isinstance(answer, dict):
        return f"the answer is a {type(answer).__name__}; {LEFT_FORM}"
    out = {}
    for key, value in answer.items():
        if not (isinstance(key, tuple) and len(key) == 2):
            return f"a key is {key!r}, not (kind, level); {LEFT_FORM}"
        try:
            out[str(key[0]), float(key[1])] = float(value)
        except (TypeError, ValueError):
            return f"at {key!r}: {value!r} is not a number; {LEFT_FORM}"
    return out


def _study_levels(rows) -> list:
    study = _study()
    return [(kind, float(lv)) for kind in REMOVING
            for lv in study.ordered_levels(rows, kind)[1:]]


def _promised(scan, sensor, kind, level) -> tuple[float, float]:
    """(the fraction ``kind`` at ``level`` keeps, its tolerance): dropout 1 - p and fog the mean
    of e^{-r/L} over the returns within L, within 4 binomial sigma; beams exactly."""
    from pco.data.corruptions import corrupt

    scan = np.asarray(scan)
    n = len(scan)
    if kind == "beams":
        return len(corrupt(scan, "beams", int(level), seed=0, sensor=sensor)) / n, 1e-9
    if kind == "dropout":
        f = 1.0 - level
    else:
        r = np.linalg.norm(scan[:, :3], axis=1)
        f = float(np.sum(np.exp(-r / level) * (r <= level)) / n)
    return f, 4 * math.sqrt(f * (1 - f) / n) + 1e-3


@exercise("08.3", "how many returns does each level leave?",
          why=lambda answer, scan, sensor, rows: _left_why(scan, sensor, rows),
          predicted=lambda answer, scan, sensor, rows: _left_same(scan, sensor, rows))
def returns_left(answer, scan, sensor, rows):
    """The fraction of the scan's returns each level of dropout, beams and fog keeps: dropout at
    p keeps 1 - p and fog at L the mean of e^{-r/L} over the returns within L (both within 4
    binomial standard deviations, whatever the seed), fewer beams their whole rings exactly."""
    got = _left_answer(answer)
    if isinstance(got, str):
        return got
    want = _study_levels(rows)
    if set(got) != set(want):
        return (f"the keys should be the study's levels {want}; yours are {sorted(got)}")
    if any(v > 1 for v in got.values()):
        return "a value is above 1: these look like counts of points; divide by len(scan)"
    r = np.linalg.norm(np.asarray(scan)[:, :3], axis=1)
    for kind, level in want:
        f, tol = _promised(scan, sensor, kind, level)
        mine = got[kind, level]
        if abs(mine - f) <= tol:
            continue
        if abs(1 - mine - f) <= tol:
            return (f"{kind} at {level:g}: {mine:.3f} is the fraction removed; the question "
                    "asks the fraction kept")
        if kind == "fog" and abs(mine - np.mean(r <= level)) <= tol:
            return (f"fog at {level:g} m: {mine:.3f} are the returns within {level:g} m; each of "
                    f"them survives only with probability e^(-r/{level:g})")
        return (f"{kind} at {level:g}: you give {mine:.3f}, the corruption keeps about {f:.3f}; "
                "apply it to the raw scan and divide the points left by the scan's")
    return None


def _left_kinds(scan, sensor, rows) -> tuple[str, str, dict, dict]:
    """(the kind that keeps fewest returns at its strongest level, the kind whose strongest
    effect on KISS-ICP's t_rel over clean is largest, kept fractions, growths)."""
    study = _study()
    kept = {kind: _promised(scan, sensor, kind, float(study.ordered_levels(rows, kind)[-1]))[0]
            for kind in REMOVING}
    growth = {kind: max(g for (m, _), curve in _growths(rows, kind, "t_rel_m").items()
                        if m == "kiss-icp" for _, g in curve[1:])
              for kind in REMOVING}
    return min(kept, key=kept.get), max(growth, key=growth.get), kept, growth


def _left_same(scan, sensor, rows) -> bool:
    removes, hurts, _, _ = _left_kinds(scan, sensor, rows)
    return removes == hurts


def _left_why(scan, sensor, rows) -> str:
    removes, hurts, kept, growth = _left_kinds(scan, sensor, rows)
    return (f"At its strongest level {removes} keeps the fewest returns (about "
            f"{kept[removes]:.1%}); "
            f"KISS-ICP's t_rel grows most over its clean value with {hurts} "
            f"(x{growth[hurts]:.2f}).")
