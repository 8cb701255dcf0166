"""What a run's numbers show, in words built from the numbers.

Every sentence here is written from a table the reproduction writes (``tables/*.csv`` of a
report, or the same rows in a notebook), so a run that changes a verdict changes the sentence
and no prose goes stale. ``summary`` gives the report's and the README's lines; the topic
functions give the notebooks' "What this shows":

* ``versus_floor``: DeepPCO against the mean-motion predictor and the other networks (Table I),
  and with ``held_out`` and ``unseen_styles`` on the held-out drives: ``standing`` (05 too);
* ``eq5``: which sub-network Eq. 5 takes the translation and the orientation from (Table II);
* ``prior``: whether DeepPCO's guess makes KISS-ICP fail earlier or later, and what checking
  it against the map buys and costs (``two_guesses``, notebook 07);
* ``robustness``: which method degrades first under each corruption, per drive (notebook 08).
"""

from __future__ import annotations

from pathlib import Path

#: how the studies' method keys read in a sentence
METHOD_NAMES = {"deeppco": "DeepPCO", "deeppco augmented": "DeepPCO augmented",
                "kiss-icp": "KISS-ICP", "kiss-icp + deeppco": "KISS-ICP from DeepPCO's guess",
                "kiss-icp two guesses": "KISS-ICP from two guesses"}

#: Table I's network rows (the report's display names), the six the paper compares
NETWORKS = ("Two-stream", "ResNet18", "DeepVO", "PointNet", "PointGrid", "DeepPCO")


class VerdictError(ValueError):
    """A table lacks the row or column a verdict is built from."""


def change(value: float, reference: float) -> str:
    """'23 % below' / '110 % above' / 'equal to': ``value`` against ``reference``."""
    pct = 100.0 * (value - reference) / reference
    if round(pct) == 0:
        return "equal to"
    return f"{abs(pct):.0f} % {'below' if pct < 0 else 'above'}"


def _column(table, sequence: str, header: str) -> str:
    col = f"{sequence}: {header}"
    if col not in table.columns:
        raise VerdictError(f"table has no column {col!r}; it has {list(table.columns)}")
    return col


def _floor_row(table) -> str:
    rows = [r for r in table.index if str(r).startswith("Mean motion")]
    if not rows:
        raise VerdictError(f"table has no mean-motion row; rows {list(table.index)}")
    return rows[0]


def versus_floor(table, sequence: str) -> str:
    """DeepPCO's t_rel on ``sequence`` against the mean-motion predictor's and its rank among
    the six networks (Table I, ``pco.results.tables.table_i`` with display names as index). With a
    "DeepPCO, mean of N seeds" row the floor is judged on that mean, not on one draw, and the
    rank on the first seed's run, a single run like each other network's."""
    from pco.studies.learned_prior import ordinal

    from pco.results.tables import HEADERS

    col = _column(table, sequence, HEADERS["t_rel_m"])
    nets = [n for n in NETWORKS if n in table.index]
    if "DeepPCO" not in nets:
        raise VerdictError(f"Table I has no DeepPCO row; rows {list(table.index)}")
    d, floor = table.loc["DeepPCO", col], table.loc[_floor_row(table), col]
    rank = 1 + sum(table.loc[n, col] < d for n in nets if n != "DeepPCO")
    below = sum(table.loc[n, col] < floor for n in nets)
    worst = ("the worst" if rank == len(nets) else
             "the best" if rank == 1 else f"the {ordinal(rank)}")
    means = [r for r in table.index if str(r).startswith("DeepPCO, mean of")]
    if not means:
        return (f"On {sequence} DeepPCO's t_rel ({d:.3f} m) is {change(d, floor)} the "
                f"mean-motion predictor's ({floor:.3f} m), so it is "
                f"{'better' if d < floor else 'worse'} than knowing only the average motion; it "
                f"is {worst} of the {len(nets)} networks, and {below} of the {len(nets)} get "
                "below that floor.")
    m = table.loc[means[0], col]
    return (f"On {sequence} {means[0]} has t_rel {m:.3f} m, {change(m, floor)} the mean-motion "
            f"predictor's ({floor:.3f} m), so it is {'better' if m < floor else 'worse'} than "
            f"knowing only the average motion; its first seed ({d:.3f} m) is {worst} of the "
            f"{len(nets)} networks' single runs, and {below} of the {len(nets)} get below that "
            "floor.")


def held_out(validation, drives, val) -> str:
    """DeepPCO (the mean of its seeds) on the whole held-out drives against the mean-motion
    predictor, its first seed's run ranked among the other networks' single runs (one rule
    with ``versus_floor``: a mean is never ranked against single runs), from
    ``table_i_validation``'s ``held out`` columns (``drives`` those of ``held_out_drives``);
    then on the pooled pairs of ``val``, which pick the epochs."""
    from pco.studies.learned_prior import ordinal

    col = "held out: t_rel (m)"
    mean = [r for r in validation.index if str(r).startswith("DeepPCO, mean of")]
    if col not in validation.columns or not mean:
        raise VerdictError(f"validation table has no {col!r} column or DeepPCO mean row")
    floor_row = _floor_row(validation)
    if "DeepPCO" not in validation.index:
        raise VerdictError(f"validation table has no DeepPCO row; rows {list(validation.index)}")
    d, floor = validation.loc[mean[0], col], validation.loc[floor_row, col]
    first = validation.loc["DeepPCO", col]  # the first seed: a single run like each other's
    nets = [n for n in NETWORKS if n in validation.index and n != "DeepPCO"]
    rank = 1 + sum(validation.loc[n, col] < first for n in nets)
    place = ("the worst" if rank == len(nets) + 1 else
             "the best" if rank == 1 else f"the {ordinal(rank)}")
    v, v_floor = (validation.loc[r, "val: t_rel (m)"] for r in (mean[0], floor_row))
    return (f"On {len(drives)} drives held out from every training ({', '.join(drives)}), "
            f"whole, {mean[0]} has t_rel {d:.3f} m, {change(d, floor)} the mean-motion "
            f"predictor's {floor:.3f} m; its first seed ({first:.3f} m) is {place} of the "
            f"{len(nets) + 1} networks' single runs; on the pooled pairs of {' and '.join(val)} "
            f"alone, which pick each run's epoch, {v:.3f} m, {change(v, v_floor)} its "
            f"{v_floor:.3f} m.")


def unseen_styles(validation, unseen, bias) -> str:
    """DeepPCO (the mean of its seeds) on the drives of unseen styles against the
    mean-motion predictor, beside the held-out drives of the training styles
    (``table_i_validation``), and its speed bias on both (``speed_bias``, % per half)."""
    mean = [r for r in validation.index if str(r).startswith("DeepPCO, mean of")]
    col, seen = "unseen styles: t_rel (m)", "held out: t_rel (m)"
    if col not in validation.columns or not mean:
        raise VerdictError(f"validation table has no {col!r} column or DeepPCO mean row")
    floor_row = _floor_row(validation)
    d, floor = validation.loc[mean[0], col], validation.loc[floor_row, col]
    drives = [str(s).zfill(2) for s in unseen[unseen.columns[0]]]
    b = bias.assign(sequence=[str(s).zfill(2) for s in bias["sequence"]]).set_index("sequence")

    def spread(kind):
        rows = b[b["drive"] == kind]
        pct = [*rows["first half (%)"], *rows["second half (%)"]]
        within = sum(abs(p) <= BIAS_TOLERANCE for p in pct)
        return (f"{min(pct):+.0f} to {max(pct):+.0f} % ({within} of {len(pct)} halves within "
                f"+-{BIAS_TOLERANCE:g} %)")

    line = (f"On {len(drives)} drives of styles no training drive has ({', '.join(drives)}), "
            f"{mean[0]} has t_rel {d:.3f} m, {change(d, floor)} the mean-motion predictor's "
            f"{floor:.3f} m")
    if seen in validation.columns:
        s_d, s_f = validation.loc[mean[0], seen], validation.loc[floor_row, seen]
        line += f", against {change(s_d, s_f)} on the held-out drives of the training styles"
    line += f"; its forward speed errs by {spread('held out, unseen style')} on them"
    if (b["drive"] == "held out, training style").any():
        line += f", by {spread('held out, training style')} on the training styles'"
    return line + "."


def standing(table_i, test, validation=None, drives=(), val=(), unseen=None, bias=None):
    """The report's first lines (``summary``) and notebook 05's, from the same rows: the test
    drives (``versus_floor``), the held-out ones if ``drives`` (``held_out``), ``unseen_styles``."""
    lines = [" ".join(versus_floor(table_i, s) for s in test)]
    lines += [held_out(validation, list(drives), list(val))] if drives else []
    return lines + ([unseen_styles(validation, unseen, bias)] if unseen is not None else [])


#: a forward-speed bias within this many % of the true step counts as none
BIAS_TOLERANCE = 5.0


def test_drive(drives, halves, sequence: str) -> str:
    """How a test drive differs from the training drives (``drives.csv``) and where DeepPCO's
    forward motion goes wrong on it (``test_drive_halves.csv``)."""
    speed = drives.set_index("sequence")["forward motion (m/frame)"]
    split = drives.set_index("sequence")["split"]
    train = speed[split == "train"]
    v = float(speed[sequence])
    faster = int((train < v).sum())
    h = halves.set_index(halves.columns[0])
    first, second = ((float(h.loc[f"{sequence}: {half} half", "forward bias (m)"]),
                      h.loc[f"{sequence}: {half} half"].get("forward bias (%)"))
                     for half in ("first", "second"))

    def word(b):
        pct = "" if b[1] is None else f" ({abs(float(b[1])):.0f} %)"
        return f"{abs(b[0]):.2f} m/frame{pct} too {'short' if b[0] < 0 else 'long'}"

    than = (f"faster than {faster}" if 2 * faster >= len(train)
            else f"slower than {len(train) - faster}")
    return (f"{sequence} drives {v:.2f} m/frame, {than} of the {len(train)} "
            f"training drives; DeepPCO's forward step is {word(first)} in its first half and "
            f"{word(second)} in its second.")


def eq5(table_ii, sequences) -> str:
    """Whether Eq. 5 takes each half of the pose from the sub-network that is better at it
    (Table II's mean rows, indexed by the report's sub-network names)."""
    trans, flow = "Translation sub-network only", "FlowNet orientation sub-network only"
    for r in (trans, flow):
        if r not in table_ii.index:
            raise VerdictError(f"Table II has no row {r!r}; rows {list(table_ii.index)}")
    parts, weaker_t, weaker_r = [], [], []
    for s in sequences:
        t, r = _column(table_ii, s, "t_rel (m)"), _column(table_ii, s, "r_rel (deg)")
        tt, ft = table_ii.loc[trans, t], table_ii.loc[flow, t]
        tr, fr = table_ii.loc[trans, r], table_ii.loc[flow, r]
        weaker_t.append(tt > ft)
        weaker_r.append(fr > tr)
        parts.append(f"on {s} t_rel {tt:.3f} m (translation net) vs {ft:.3f} m (FlowNet), "
                     f"r_rel {tr:.3f} vs {fr:.3f} deg")
    n = len(sequences)

    def taken(weaker: list[bool], half: str, source: str) -> str:
        k = sum(weaker)
        if k == 0:
            return f"Eq. 5 takes the better {half} ({source}) on every test drive"
        return (f"Eq. 5 takes the weaker {half} ({source}) on {k} of {n} test drives: there "
                f"DeepPCO would be more accurate with the other sub-network's {half}")

    return (f"{taken(weaker_t, 'translation', 'from the Translation Sub-Network')}; "
            f"{taken(weaker_r, 'orientation', 'from FlowNet')} ({'; '.join(parts)}).")


def prior(rows, sequence: str) -> list[str]:
    """Notebook 07: the skip at which KISS-ICP starts failing with each guess, and what
    DeepPCO's guess does on the featureless road (rows of ``learned_prior.study``)."""
    from pco.studies.learned_prior import failing_skip, failures_by_skip, ordinal

    rows = _records(rows)
    plain, guided = "kiss-icp", "kiss-icp + deeppco"
    k = {m: failing_skip(rows, sequence, m) for m in (plain, guided)}
    counts = {m: failures_by_skip(rows, sequence, m) for m in (plain, guided)}
    top = max(counts[plain])

    def when(m):
        return (f"from every {ordinal(k[m])} scan on" if k[m]
                else f"at no skip up to every {ordinal(top)} scan")

    if k[plain] == k[guided]:
        how = "at the same skip"
    elif k[guided] is None or (k[plain] is not None and k[guided] > k[plain]):
        how = "later"
    else:
        how = "earlier"
    lines = [f"With scans dropped from drive {sequence}, KISS-ICP from its constant-velocity "
             f"guess fails more often than with every scan {when(plain)}, and from DeepPCO's "
             f"guess {when(guided)}: the learned guess makes it fail {how}."]
    feat = {r["method"]: r for r in rows if r["drive"] == "featureless"}
    if plain in feat and guided in feat:
        a, b = feat[plain], feat[guided]
        ratio = b["t_err_pct"] / a["t_err_pct"]
        lines.append(
            f"On the featureless road KISS-ICP from DeepPCO's guess fails on {b['failures']} "
            f"frames against {a['failures']} from constant velocity and drifts "
            f"{b['t_err_pct']:.2f} % against {a['t_err_pct']:.2f} % "
            f"({_times(ratio)} {'worse' if ratio > 1 else 'better'}).")
    if any(r["method"] == "kiss-icp two guesses" for r in rows):
        lines += two_guesses(rows, sequence)
    return lines


def two_guesses(rows, sequence: str) -> list[str]:
    """Notebook 07: what registering from both guesses and keeping the better-fitting
    registration buys against constant velocity alone (failures on every drive, at the first
    skip where constant velocity fails, drift on the featureless road) and what it costs
    (frames per second), rows of ``learned_prior.study``."""
    from pco.studies.learned_prior import failing_skip, failures_by_skip, ordinal

    rows = _records(rows)
    plain, two = "kiss-icp", "kiss-icp two guesses"
    by = {(r["drive"], r["method"]): r for r in rows}
    drives = [d for d in dict.fromkeys(r["drive"] for r in rows)
              if (d, plain) in by and (d, two) in by]
    if not drives:
        raise VerdictError(f"no drive has both a {plain!r} and a {two!r} row")
    more = [f"{d} ({by[d, two]['failures']} against {by[d, plain]['failures']})"
            for d in drives if by[d, two]["failures"] > by[d, plain]["failures"]]
    head = ("KISS-ICP from two guesses (constant velocity's and DeepPCO's, keeping the "
            "registration that fits the local map better) fails on ")
    lines = [head + ("no more frames than from constant velocity on every drive of the study"
                     if not more else f"more frames than from constant velocity on "
                     f"{len(more)} of the {len(drives)} drives: {', '.join(more)}")]
    k = failing_skip(rows, sequence, plain)
    if k is None:
        lines[0] += (f"; from constant velocity alone it fails more often than with every scan "
                     f"at no skip of drive {sequence}, so there is no failure to win back")
    else:
        a, b = (failures_by_skip(rows, sequence, m)[k] for m in (two, plain))
        word = "fewer" if a < b else "as many" if a == b else "more"
        lines[0] += (f"; at every {ordinal(k)} scan of drive {sequence}, where constant velocity "
                     f"starts failing, {a} frames against {b} ({word})")
    lines[0] += "."
    if ("featureless", two) in by and ("featureless", plain) in by:
        a, b = by["featureless", two]["t_err_pct"], by["featureless", plain]["t_err_pct"]
        lines.append(f"On the featureless road it drifts {a:.2f} % against {b:.2f} % from "
                     f"constant velocity ({change(a, b)} it).")
    fps = {m: sum(by[d, m]["fps"] for d in drives) / len(drives) for m in (two, plain)}
    lines.append(f"It costs time: {fps[two]:.1f} frames per second against the plain run's "
                 f"{fps[plain]:.1f}, {_times(fps[plain] / fps[two])} slower (means over the "
                 "study's drives on one core, DeepPCO's pass included).")
    return lines


def robustness(rows, sequences=None, factor: float = 2.0) -> list[str]:
    """Notebook 08: per corruption and per drive, which method's t_rel reaches ``factor``
    times its clean value first, at which level, and which improve instead."""
    from pco.data.corruptions import UNITS
    from pco.studies.robustness import breaking_level, growth, ordered_levels

    rows = _records(rows)
    sequences = sequences or list(dict.fromkeys(r["sequence"] for r in rows))
    lines, icp_improves = [], []
    for kind in dict.fromkeys(r["kind"] for r in rows):
        order = ordered_levels(rows, kind)
        unit = UNITS.get(kind, "")
        per_drive = []
        for s in sequences:
            broke = breaking_level(rows, kind, factor, sequence=s)
            said = []
            for m, lv in sorted(broke.items(),
                                key=lambda kv: order.index(kv[1]) if kv[1] is not None else 99):
                g = growth(rows, kind, m, sequence=s)
                worst = max(list(g.items())[1:], key=lambda kv: kv[1])
                best = min(list(g.items())[1:], key=lambda kv: kv[1])
                name = METHOD_NAMES.get(m, m)
                if lv is not None:
                    said.append(f"{name} at {_level(lv, unit)} (x{g[lv]:.2f})")
                elif best[1] < 0.9:
                    said.append(f"{name} improves (x{best[1]:.2f} at {_level(best[0], unit)})")
                    if m == "kiss-icp":
                        icp_improves.append(f"{kind} on {s}")
                else:
                    said.append(f"{name} never (x{worst[1]:.2f} at most)")
            first = [m for m, lv in broke.items() if lv is not None
                     and order.index(lv) == min(order.index(v) for v in broke.values()
                                                if v is not None)]
            head = (f"{' and '.join(METHOD_NAMES.get(m, m) for m in first)} first"
                    if first else "none")
            per_drive.append(f"on {s} {head}: {', '.join(said)}")
        lines.append(f"{kind}, t_rel twice its clean value: " + "; ".join(per_drive) + ".")
    if icp_improves:
        lines.append(f"KISS-ICP scores better on degraded scans ({', '.join(icp_improves)}): a "
                     "degraded input that improves ICP points at the simulated world, not at ICP.")
    return lines


def robustness_short(rows, factor: float = 2.0) -> str:
    """One line: per corruption and drive, the method whose t_rel reaches ``factor`` times its
    clean value at the mildest level, and where KISS-ICP improves on degraded scans."""
    from pco.data.corruptions import UNITS
    from pco.studies.robustness import breaking_level, growth, ordered_levels

    rows = _records(rows)
    sequences = list(dict.fromkeys(r["sequence"] for r in rows))
    parts, improves = [], []
    for kind in dict.fromkeys(r["kind"] for r in rows):
        order, unit = ordered_levels(rows, kind), UNITS.get(kind, "")
        said = []
        for s in sequences:
            broke = {m: lv for m, lv in breaking_level(rows, kind, factor, sequence=s).items()
                     if lv is not None}
            if broke:
                lv = min(broke.values(), key=order.index)
                names = " and ".join(METHOD_NAMES.get(m, m) for m, v in broke.items() if v == lv)
                said.append(f"{names} at {_level(lv, unit)} on {s}")
            else:
                said.append(f"none on {s}")
            if min(list(growth(rows, kind, "kiss-icp", sequence=s).values())[1:]) < 0.9:
                improves.append(f"{kind} on {s}")
        parts.append(f"{kind}: {', '.join(said)}")
    line = "; ".join(parts) + "."
    if improves:
        line += (f" KISS-ICP improves on degraded scans ({', '.join(improves)}): a degraded "
                 "input that improves ICP points at the simulated world, not at ICP.")
    return line


def summary(folder: Path) -> list[str]:
    """3-7 lines for the top of REPORT.md and the README's results block, from a report
    folder's ``tables/*.csv`` and ``config.yaml``: what it shows, what not, and why."""
    import pandas as pd
    import yaml

    folder = Path(folder)
    tables = folder / "tables"
    read = lambda name: pd.read_csv(tables / f"{name}.csv", dtype={"sequence": str})  # noqa: E731
    cfg = yaml.safe_load((folder / "config.yaml").read_text())
    test = [str(s).zfill(2) for s in cfg["data"]["test"]]
    table_i = read("table_i").set_index("model")
    held, unseen = ((tables / f"{n}.csv").is_file()
                    for n in ("held_out_drives", "table_i_unseen_styles"))
    lines = standing(table_i, test, read("table_i_validation").set_index("model")
                     if held or unseen else None,
                     [str(s).zfill(2) for s in read("held_out_drives").columns[1:]] if held else (),
                     [str(s).zfill(2) for s in cfg["data"].get("val") or []],
                     read("table_i_unseen_styles") if unseen else None,
                     read("speed_bias") if unseen else None)
    if (tables / "drives.csv").is_file() and (tables / "test_drive_halves.csv").is_file():
        lines.append("Why: " + " ".join(test_drive(read("drives"), read("test_drive_halves"), s)
                                        for s in test))
    lines.append(eq5(read("table_ii").set_index("model"), test))
    if (tables / "prior.csv").is_file():
        prior_rows = read("prior")
        said = [line for s in cfg.get("prior", {}).get("sequences", [])
                for line in prior(prior_rows, str(s).zfill(2))]
        lines.append("Beyond the paper (07): " + " ".join(said))
    if (tables / "robustness.csv").is_file():
        lines.append("Beyond the paper (08), the method whose t_rel doubles first, per "
                     f"corruption and drive: {robustness_short(read('robustness'))}")
    lines.append(limits(cfg))
    return lines


def limits(cfg: dict) -> str:
    """What a report's runs cannot show, from its config (a dict): the sizes and DeepPCO's
    epochs against the paper's (Section V-B)."""
    real = bool(cfg["data"].get("kitti_root"))
    e, m = cfg["encoding"], cfg["model"]
    epochs = (cfg.get("recipes") or {}).get("deeppco", {}).get("epochs", cfg["train"]["epochs"])
    return ("What it does not show: "
            + ("" if real else "whether the paper's numbers hold on KITTI, because these are "
               f"synthetic drives of {cfg['data']['frames']} scans, ")
            + f"{e['height']}x{e['width']} images, networks at width {m['width']:g} and "
            f"{epochs} epochs of DeepPCO against the paper's 64x1800, width 1 and 30 epochs: "
            "the orderings and the gaps to the mean-motion floor are this code on this data, "
            "not the paper's values.")


def _level(level, unit: str) -> str:
    """0.9 fraction lost, 16 rings; a switch (motion distortion) as 'on'."""
    return "on" if unit == "on" else f"{level:g} {unit}"


def _records(rows) -> list[dict]:
    """Rows as a list of dicts, from a list or a DataFrame (a table read from CSV)."""
    if hasattr(rows, "to_dict"):
        records = rows.to_dict("records")
        for r in records:  # CSV reads '04' as 4
            if "sequence" in r and not isinstance(r["sequence"], str):
                r["sequence"] = str(int(r["sequence"])).zfill(2)
        return records
    return list(rows)


def _times(ratio: float) -> str:
    r = ratio if ratio >= 1 else 1 / ratio
    return f"{r:.0f}x" if r >= 10 else f"{r:.1f}x"


def bullet_block(lines: list[str]) -> str:
    """The lines as a Markdown list."""
    return "\n".join(f"- {line}" for line in lines)


__all__ = ["change", "versus_floor", "held_out", "unseen_styles", "standing", "test_drive", "eq5",
           "prior", "two_guesses", "robustness", "robustness_short", "summary", "bullet_block",
           "VerdictError"]
