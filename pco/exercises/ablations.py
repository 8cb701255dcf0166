"""The exercises of notebook 06-ablations: each judge computes what is right from the inputs the
notebook passes it (see ``pco.exercises``).

* 06.1 takes ``runs``, Table II's runs (model -> one result per seed, each sequence -> metrics,
  ``pco.evaluation.experiments.model_results``' shape), and judges Welch's t and the seeds a
  gap of two standard errors needs, column by column.
* 06.2 takes the ground-truth ``poses`` of one drive, the two ``heads``' predicted relative
  poses (name -> (N-1, 6) array, the Translation Sub-Network's first), ``Tr`` and the KITTI
  segment ``lengths``, and judges the metrics of the four combinations of Eq. 5.
"""

from __future__ import annotations

import numpy as np

from pco.exercises import exercise


def fingerprint(*arrays) -> str:
    """A digest of arrays (None allowed): the same inputs give the same one."""
    import hashlib

    h = hashlib.sha1()
    for a in arrays:
        h.update(b"none" if a is None else np.ascontiguousarray(a, dtype=np.float64).tobytes())
    return h.hexdigest()

#: Table II's two sub-networks: a the translation net, b FlowNet (t = (mean a - mean b) / se)
SUBNETS = ("translation_subnet", "flownet_subnet")
#: Table II's two numbers per drive
METRICS = ("t_rel_m", "r_rel_deg")
#: the columns of Table II as the notebook prints them, and the metrics' keys
HEADERS = {"t_rel_m": "t_rel (m)", "r_rel_deg": "r_rel (deg)"}
#: what a row of an answer may call a metric: its header or its key
LABELS = {**{v: k for k, v in HEADERS.items()}, **{k: k for k in HEADERS}}
#: relative tolerance of a computed number
RTOL = 1e-4


def as_frame(answer, what: str, columns=()):
    """``answer`` as a DataFrame (a DataFrame, a dict of rows {row: {column: value}}, or a dict
    of ``columns`` {column: {row: value}}), or a hint (a str) when it is none of these."""
    import pandas as pd

    if isinstance(answer, dict):
        try:
            if columns and set(columns) <= set(answer):
                return pd.DataFrame(answer)
            answer = pd.DataFrame.from_dict(answer, orient="index")
        except (TypeError, ValueError):
            return ("The answer is a dict that is not one of rows {row: {column: value}}; "
                    + what)
    if not isinstance(answer, pd.DataFrame):
        return f"The answer is a {type(answer).__name__}; {what}"
    return answer


def numbers(frame, columns, key_of, what: str):
    """{row key: {column: float}} of a DataFrame answer, the rows named by ``key_of(index)``
    (None for an index it does not know), or a hint."""
    missing = [c for c in columns if c not in frame.columns]
    if missing:
        return f"No column {', '.join(map(repr, missing))} (it has {list(frame.columns)}); {what}"
    rows = {}
    for index, row in frame.iterrows():
        key = key_of(index)
        if key is None:
            return f"A row is named {index!r}; {what}"
        try:
            rows[key] = {c: float(row[c]) for c in columns}
        except (TypeError, ValueError):
            return f"Row {index!r} holds a value that is not a number; {what}"
    return rows


# -------------------- 06.1 is the gap larger than the noise?

WELCH_FORM = ("give a pandas DataFrame with one row per column of Table II, indexed (sequence, "
              "metric) like ('04', 't_rel (m)'), and the columns 't' (Welch's t of the translation "
              "net minus FlowNet) and 'seeds' (n = 2 (2 sigma / delta)^2, not rounded)")


def _samples(runs, seq, metric):
    return [np.array([float(r[seq][metric]) for r in runs[m]]) for m in SUBNETS]


def _welch(runs) -> dict:
    """(sequence, metric) -> the numbers of that column of Table II, from the runs."""
    out = {}
    for seq in sorted(runs[SUBNETS[0]][0]):
        for metric in METRICS:
            a, b = _samples(runs, seq, metric)
            va, vb = a.var(ddof=1), b.var(ddof=1)
            gap = a.mean() - b.mean()
            sigma = np.sqrt((va + vb) / 2)
            out[seq, metric] = {
                "t": gap / np.sqrt(va / len(a) + vb / len(b)),
                "seeds": 2 * (2 * sigma / abs(gap)) ** 2, "n": len(a),
                # the likely slips, to name them in a hint
                "ddof 0": gap / np.sqrt(a.var() / len(a) + b.var() / len(b)),
                "no sqrt(n)": gap / np.sqrt(va + vb),
                "one sample's sigma": 2 * (2 * np.sqrt(va) / abs(gap)) ** 2}
    return out


def _welch_key(index):
    if isinstance(index, tuple) and len(index) == 2 and str(index[1]) in LABELS:
        return str(index[0]), LABELS[str(index[1])]
    return None


def _close(value, reference) -> bool:
    return bool(np.isclose(value, reference, rtol=RTOL, atol=1e-12))


def _welch_why(answer, runs) -> str:
    truth = _welch(runs)
    wide = [f"{s} {HEADERS[m]}" for (s, m), v in truth.items() if abs(v["t"]) > 2]
    seeds = [v["seeds"] for v in truth.values()]
    n = next(iter(truth.values()))["n"]
    return ("Welch's t is the gap of the means over its standard error sqrt(s_a^2/n_a + "
            "s_b^2/n_b), each sample with its own variance; with n seeds each that error is "
            "sqrt(2 sigma^2/n), which is delta/2 at n = 2 (2 sigma/delta)^2. "
            f"Here {len(wide)} of {len(truth)} columns have |t| > 2"
            + (f" ({', '.join(wide)})" if wide else "")
            + f", and a 2-standard-error gap needs {min(seeds):.1f} to {max(seeds):.1f} seeds "
            f"per sub-network against the {n} seeds run.")


@exercise("06.1", "is the gap larger than the noise?", why=_welch_why,
          predicted=lambda answer, runs: bool(any(abs(v["t"]) > 2 for v in _welch(runs).values())))
def welch_gap(answer, runs):
    """Per column of Table II (sequence x metric): Welch's t = (mean a - mean b) /
    sqrt(s_a^2/n_a + s_b^2/n_b), a the translation net's runs, b FlowNet's, s^2 with ddof 1, and
    the seeds n = 2 (2 sigma / delta)^2 that make the gap delta two standard errors wide, sigma
    = sqrt((s_a^2 + s_b^2) / 2) (Section V-F a, Table II); both to a relative 1e-4, the seeds
    also rounded up."""
    frame = as_frame(answer, WELCH_FORM)
    if isinstance(frame, str):
        return frame
    rows = numbers(frame, ("t", "seeds"), _welch_key, WELCH_FORM)
    if isinstance(rows, str):
        return rows
    truth = _welch(runs)
    if set(rows) != set(truth):
        return (f"The rows are {sorted(rows)}, Table II's columns {sorted(truth)}: one row per "
                "sequence and metric")
    for (seq, metric), want in truth.items():
        got, where = rows[seq, metric], f"{seq} {HEADERS[metric]}"
        if _close(got["t"], want["t"]):
            pass
        elif _close(got["t"], -want["t"]):
            return (f"{where}: t has the wrong sign; it is the translation net's mean minus "
                    "FlowNet's, negative where the translation net errs less")
        elif _close(got["t"], want["ddof 0"]):
            return (f"{where}: this t uses the variance with ddof 0 (numpy's default); the "
                    "sample variance s^2 is var(ddof=1)")
        elif _close(got["t"], want["no sqrt(n)"]):
            return (f"{where}: this divides the gap by the spread of one run, not by the "
                    "standard error of the mean: divide each variance by its number of runs")
        else:
            return (f"{where}: t = {got['t']:.4g} is not Welch's t; compare your t by hand with "
                    "scipy.stats.ttest_ind(a, b, equal_var=False), a the translation net's runs")
    for (seq, metric), want in truth.items():
        got, where = rows[seq, metric]["seeds"], f"{seq} {HEADERS[metric]}"
        if _close(got, want["seeds"]) or got == np.ceil(want["seeds"]):
            continue
        if _close(got, want["seeds"] / 2):
            return (f"{where}: the seeds are half of what they should be; the gap of two means "
                    "has the variance of both, 2 sigma^2 / n, hence the factor 2 in front")
        if _close(got, want["one sample's sigma"]):
            return (f"{where}: sigma here is one sub-network's spread; take the pooled "
                    "sigma = sqrt((s_a^2 + s_b^2) / 2)")
        return (f"{where}: seeds = {got:.4g} do not make the gap two standard errors wide; "
                "solve sqrt(2 sigma^2 / n) = delta / 2 for n, delta the gap of the means")
    return None


# -------------------- 06.2 Eq. 5 in all four combinations

COMBO_COLUMNS = ("t_rel_m", "r_rel_deg", "t_err_pct")


def _combo_form(heads) -> str:
    names = list(heads)
    return ("give a pandas DataFrame with one row per combination, indexed (p from, q from) "
            f"with the heads' names {names} (e.g. ({names[0]!r}, {names[-1]!r})), and the "
            f"columns {', '.join(COMBO_COLUMNS)} of evaluate_predictions")


_LAST: dict = {}


def _combos(poses, heads, Tr, lengths) -> dict:
    """(p from, q from) -> the metrics of the prediction [p of one head, q of the other]; the
    last inputs' kept, since a check asks for them three times (judge, why, prediction)."""
    from pco.evaluation.metrics import evaluate_predictions

    key = (fingerprint(poses, Tr, *heads.values()), tuple(map(str, heads)),
           None if lengths is None else tuple(lengths))
    if _LAST.get("key") == key:
        return _LAST["combos"]
    out = {}
    for p_from, p_pred in heads.items():
        for q_from, q_pred in heads.items():
            v = np.hstack([np.asarray(p_pred)[:, :3], np.asarray(q_pred)[:, 3:]])  # Eq. 5
            r = evaluate_predictions(poses, v, Tr=Tr, lengths=lengths)
            out[p_from, q_from] = {k: float(r[k]) for k in COMBO_COLUMNS}
    _LAST.update(key=key, combos=out)
    return out


def _own_and_eq5(poses, heads, Tr, lengths):
    """t_err of the first head's p with its own q and with the other head's q (Eq. 5)."""
    combos = _combos(poses, heads, Tr, lengths)
    first, other = list(heads)[0], list(heads)[-1]
    return combos, combos[first, first]["t_err_pct"], combos[first, other]["t_err_pct"]


def _combo_why(answer, poses, heads, Tr=None, lengths=None) -> str:
    combos, own, eq5 = _own_and_eq5(poses, heads, Tr, lengths)
    first, other = list(heads)[0], list(heads)[-1]
    return ("t_rel depends on the predicted translations only and r_rel on the orientations "
            "only, so each combination has its heads' own; the drift of the integrated path "
            "depends on both, since every orientation error turns all the later steps: with "
            f"the {first}'s p, t_err is {own:.2f} % with its own q and {eq5:.2f} % with the "
            f"{other}'s.")


def _same_drift(answer, poses, heads, Tr=None, lengths=None) -> bool:
    _, own, eq5 = _own_and_eq5(poses, heads, Tr, lengths)
    return bool(np.isclose(own, eq5, rtol=1e-3))


@exercise("06.2", "Eq. 5 in all four combinations", why=_combo_why, predicted=_same_drift)
def eq5_combinations(answer, poses, heads, Tr=None, lengths=None):
    """The four predictions [p of one head, q of one head] (Eq. 5, v = [p, q]), each evaluated by
    ``evaluate_predictions(poses, v, Tr=Tr, lengths=lengths)``: t_rel (m), r_rel (deg) and
    t_err (%) of each, to a relative 1e-4."""
    form = _combo_form(heads)
    frame = as_frame(answer, form)
    if isinstance(frame, str):
        return frame
    names = [str(n) for n in heads]

    def key_of(index):
        ok = isinstance(index, tuple) and len(index) == 2 and all(str(i) in names for i in index)
        return (str(index[0]), str(index[1])) if ok else None

    rows = numbers(frame, COMBO_COLUMNS, key_of, form)
    if isinstance(rows, str):
        return rows
    truth = _combos(poses, dict(zip(names, heads.values())), Tr, lengths)
    if set(rows) != set(truth):
        return f"The rows are {sorted(rows)}; the four combinations are {sorted(truth)}"

    def matches(got, want, columns=COMBO_COLUMNS):
        return all(_close(got[c], want[c]) for c in columns)

    if all(matches(rows[p, q], truth[q, p]) for p, q in truth) and any(
            not matches(rows[p, q], truth[p, q]) for p, q in truth):
        return ("The p and q are swapped: v = [p, q] (Eq. 5), the first three numbers of a 6-DoF "
                "row are the translation p, taken from the 'p from' head")
    for (p, q), want in truth.items():
        got = rows[p, q]
        if matches(got, want):
            continue
        if p != q and _close(got["t_err_pct"], truth[p, p]["t_err_pct"]) and matches(
                got, want, ("t_rel_m", "r_rel_deg")):
            return (f"Row ({p}, {q}): this t_err is that of the {p}'s own prediction; the drift "
                    "of a combination is not separable: evaluate the combined prediction")
        if _close(got["r_rel_deg"], np.radians(want["r_rel_deg"])):
            return f"Row ({p}, {q}): r_rel is in radians; evaluate_predictions gives it in degrees"
        wrong = [c for c in COMBO_COLUMNS if not _close(got[c], want[c])]
        return (f"Row ({p}, {q}): {', '.join(wrong)} do not match that combination; evaluate "
                "np.hstack([p_pred[:, :3], q_pred[:, 3:]]) with evaluate_predictions(poses, "
                "..., Tr=Tr, lengths=lengths)")
    return None
