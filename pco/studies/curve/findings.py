"""What the curve's runs show: the means and spreads per point, the power-law fit, the
verdict in sentences built from the numbers, and the committed report (written and read)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from pco.config.profile import Config, for_model, relative_path
from pco.studies.curve.design import (MODEL, PAPER_PAIRS, SCORES, TARGET_GAIN, CurveError,
                                      curve_config, curve_drives, identity, report_folder,
                                      same_identity, scored_drives)
from pco.studies.curve.runs import run_curve


def summarise(rows: list[dict]):
    """Per point: the mean and the spread (std over seeds, ddof 1; 0 for one seed) of every
    score, and DeepPCO against the mean-motion predictor (%)."""
    import pandas as pd

    df = pd.DataFrame(rows)
    scores = [c for c in SCORES if c in df.columns]
    g = df.groupby("pairs")[scores]
    out = g.mean().add_suffix(" mean").join(g.std(ddof=1).fillna(0.0).add_suffix(" std"))
    out.insert(0, "seeds", df.groupby("pairs").size())
    out["vs mean motion (%)"] = 100.0 * (out["deeppco mean"] / out["mean_motion mean"] - 1.0)
    if "unseen_deeppco mean" in out:
        out["unseen vs mean motion (%)"] = 100.0 * (
            out["unseen_deeppco mean"] / out["unseen_mean_motion mean"] - 1.0)
    return out


def power_law(summary) -> dict | None:
    """t_rel = a * pairs^-b fitted (least squares in log-log) to DeepPCO's means; None with
    fewer than three points or when the curve is not still falling at its largest size.
    With the pairs at which it would be ``TARGET_GAIN`` below the largest point's mean
    motion, and its value at the paper's ``PAPER_PAIRS``."""
    means = summary["deeppco mean"].to_numpy()
    if len(summary) < 3 or means[-1] >= means[-2]:  # not still falling at the largest size
        return None
    x, y = np.log(summary.index.to_numpy(float)), np.log(means)
    slope, intercept = np.polyfit(x, y, 1)
    if slope >= 0:
        return None
    a, b = float(np.exp(intercept)), float(-slope)
    floor = float(summary["mean_motion mean"].iloc[-1])  # the largest point's constant guess
    goal = (1.0 - TARGET_GAIN) * floor
    return {"a": a, "b": b, "range": (int(summary.index.min()), int(summary.index.max())),
            "goal_m": goal, "pairs_for_goal": float((a / goal) ** (1.0 / b)),
            "at_paper_m": a * PAPER_PAIRS ** -b}


def verdict(summary, fit: dict | None) -> list[str]:
    """What the curve shows, in sentences built from its numbers."""
    from pco.studies.verdicts import change

    lo, hi = summary.index.min(), summary.index.max()
    first, last = summary.loc[lo], summary.loc[hi]
    lines = [f"From {lo:,} to {hi:,} distinct pairs DeepPCO's t_rel on the held-out drives "
             f"goes from {first['deeppco mean']:.3f} to {last['deeppco mean']:.3f} m "
             f"(± {last['deeppco std']:.3f} over {int(last['seeds'])} "
             f"seed{'s' * (int(last['seeds']) != 1)} at the largest), "
             f"{change(last['deeppco mean'], last['mean_motion mean'])} the mean-motion "
             f"predictor ({last['mean_motion mean']:.3f} m)."]
    beats = [int(n) for n, r in summary.iterrows()
             if r["deeppco mean"] <= (1.0 - TARGET_GAIN) * r["mean_motion mean"]]
    lines.append(f"It is {TARGET_GAIN:.0%} below the constant guess from {beats[0]:,} pairs on."
                 if beats else f"At no size is it {TARGET_GAIN:.0%} below the constant guess.")
    heads = {"translation_subnet": "the Translation Sub-Network's",
             "flownet_subnet": "the FlowNet sub-network's"}
    best = min(heads, key=lambda h: last[f"{h} mean"])
    lines.append(f"At {hi:,} pairs {heads[best]} own translation is the better one "
                 f"({last[f'{best} mean']:.3f} m against "
                 f"{last[f'{min(set(heads) - {best})} mean']:.3f} m).")
    if "unseen_deeppco mean" in summary:
        lines.append(f"On the drives of unseen styles it goes from "
                     f"{first['unseen_deeppco mean']:.3f} to {last['unseen_deeppco mean']:.3f} m "
                     f"(± {last['unseen_deeppco std']:.3f}), "
                     f"{change(last['unseen_deeppco mean'], last['unseen_mean_motion mean'])} "
                     f"their mean-motion predictor ({last['unseen_mean_motion mean']:.3f} m), "
                     f"its speed off by {last['unseen_bias mean']:.1f} % on a half on average "
                     f"against {last['deeppco_bias mean']:.1f} % on the held-out drives of the "
                     "training styles.")
    tailed = summary[summary["tail_deeppco mean"].notna()] if "tail_deeppco mean" in summary \
        else summary.iloc[:0]
    if len(tailed):
        at, t = tailed.index.max(), tailed.loc[tailed.index.max()]
        tail = change(t["tail_deeppco mean"], t["tail_mean_motion mean"])
        held = change(t["deeppco mean"], t["mean_motion mean"])
        kinder = (t["tail_deeppco mean"] / t["tail_mean_motion mean"]
                  < t["deeppco mean"] / t["mean_motion mean"])
        lines.append(f"At {at:,} pairs, on the stretch after their pairs the runs are {tail} the "
                     f"constant guess, on the held-out drives {held} it: "
                     + ("the tails, on the streets and at the speeds of the training pairs, "
                        "flatter them." if kinder else
                        "here the tails are no kinder than the held-out drives."))
    if fit is None:
        lines.append("The curve is not still falling at its largest size: no power law fitted.")
    else:
        lines.append(f"A power law fitted to the means ({fit['range'][0]:,}-{fit['range'][1]:,} "
                     f"pairs: t_rel ~ pairs^-{fit['b']:.2f}, a fit, not a measurement outside "
                     f"that range) is {TARGET_GAIN:.0%} below the constant guess at about "
                     f"{_count(fit['pairs_for_goal'])} pairs and gives {fit['at_paper_m']:.3f} m "
                     f"at the paper's {PAPER_PAIRS:,}.")
    return lines


def _count(n: float) -> str:
    """A count for a sentence: '12,300' (three significant digits), '4.5e+09' beyond a billion."""
    return f"{n:.2g}" if n >= 1e9 else f"{float(f'{n:.3g}'):,.0f}"


#: the report's column of each score (t_rel in m, a bias in %)
LABELS = {"deeppco": "DeepPCO (m)", "translation_subnet": "Translation SN (m)",
          "flownet_subnet": "FlowNet SN (m)", "mean_motion": "mean motion (m)",
          "deeppco_bias": "DeepPCO speed bias (%)", "unseen_deeppco": "unseen: DeepPCO (m)",
          "unseen_mean_motion": "unseen: mean motion (m)",
          "unseen_bias": "unseen: DeepPCO speed bias (%)", "tail_deeppco": "tail: DeepPCO (m)",
          "tail_mean_motion": "tail: mean motion (m)"}


def display_table(summary):
    """The report's table: per point the seeds, each score's mean and DeepPCO's spread."""
    import pandas as pd

    out = pd.DataFrame({"seeds": summary["seeds"].astype(int).astype(str)}, index=summary.index)
    for key, label in LABELS.items():
        if f"{key} mean" in summary:
            out[label] = summary[f"{key} mean"]
        if key in ("deeppco", "unseen_deeppco") and f"{key} std" in summary:
            out[label.replace(" (m)", " ± (m)")] = summary[f"{key} std"]
    out["DeepPCO vs mean motion (%)"] = summary["vs mean motion (%)"]
    if "unseen vs mean motion (%)" in summary:
        out["unseen: DeepPCO vs mean motion (%)"] = summary["unseen vs mean motion (%)"]
    return out


def _markdown(table) -> str:
    """The table in Markdown, a score a point does not have (the tail of every pair) blank."""
    return table.astype(object).where(table.notna(), None).to_markdown(floatfmt=".4f",
                                                                       missingval="")


def write_curve(cfg: Config, rows: list[dict], folder: Path, command: str, wall_s: float,
                machine: str) -> Path:
    """``curve.md`` (the command, machine, table, fit and verdict), ``runs.csv`` (one row
    per run), ``curve.csv`` (per point), ``curve.png`` and ``tails.png``; returns the .md."""
    import pandas as pd

    from pco.results.tables import write_table
    from pco.viz.curve import plot_curve, plot_tails

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    summary = summarise(rows)
    fit = power_law(summary)
    write_table(pd.DataFrame(rows).set_index(["pairs", "seed"]), folder / "runs")
    write_table(summary, folder / "curve")
    plot_curve(summary, fit).savefig(folder / "curve.png", dpi=110, bbox_inches="tight")
    plot_tails(rows).savefig(folder / "tails.png", dpi=110, bbox_inches="tight")
    (folder / "identity.json").write_text(json.dumps(identity(cfg), indent=1))
    c, t = cfg.curve, for_model(cfg, MODEL).train
    picked = (f"on the whole drives {', '.join(cfg.data.val)}" if cfg.data.val
              else "on the tail of its pairs")
    precision = sorted({r.get("precision", "float32") for r in rows})
    text = ["# How much data DeepPCO needs: the learning curve", "",
            f"Written by `{command}` on {machine}, {wall_s / 60:.0f} min wall "
            f"({', '.join(precision)} training). Profile `{cfg.name}`: DeepPCO at width "
            f"{cfg.model.width:g}, {cfg.encoding.height}x{cfg.encoding.width} images, the "
            f"profile's recipe (batch {t.batch_size}, lr {t.lr:g}), {c.steps} optimizer steps "
            f"per run at every size; the first pairs of each of drives "
            f"{', '.join(curve_drives(cfg))} ({relative_path(curve_config(cfg).data_root)}, the "
            f"profile's own: its largest point is the profile's training set), each run's epoch "
            f"picked {picked}; scored on the whole drives {', '.join(scored_drives(cfg))}"
            + (f" and on those of unseen styles {', '.join(cfg.unseen)}" if cfg.unseen else "")
            + ", never trained on (the test drives are not used).",
            "", "t_rel (m), the mean over the drives of each drive's own (Table I's RMSE), on the "
            "held-out drives of the training styles; unseen: on the drives of unseen styles; "
            "tail: on the stretch after each run's pairs, pooled (none at the largest point, "
            "which trains on every pair). Speed bias: the mean over the drives' halves of the "
            "absolute forward-speed bias. The mean over seeds, and DeepPCO's spread (std, "
            "ddof 1). SN: DeepPCO's sub-networks, each head's own translation.", "",
            _markdown(display_table(summary)), "", "![curve](curve.png)", "",
            "![tails](tails.png)", "", "## What it shows", "",
            *[f"- {line}" for line in verdict(summary, fit)], ""]
    path = folder / "curve.md"
    path.write_text("\n".join(text))
    return path


def read_curve(cfg: Config) -> tuple[list[dict], list[str]]:
    """The rows of the profile's committed curve and why it is stale (empty: current)."""
    import pandas as pd

    folder = report_folder(cfg)
    if not (folder / "runs.csv").is_file():
        raise CurveError(f"no learning curve at {relative_path(folder)} (runs.csv): "
                         f"`make curve PROFILE={cfg.name}` makes it")
    rows = pd.read_csv(folder / "runs.csv").to_dict("records")
    saved = json.loads((folder / "identity.json").read_text())
    same = same_identity(saved, identity(cfg))
    stale = [f"{key} changed since it was made" for key, ok in same.items() if not ok]
    return rows, stale


def curve_rows(cfg: Config, verbose: bool = True) -> list[dict]:
    """Notebook 09's rows: trained here when the profile says so (``curve.notebook_trains``,
    tiny), else the committed report's, with a printed line if it is stale."""
    if cfg.curve.notebook_trains:
        return run_curve(cfg, verbose)
    rows, stale = read_curve(cfg)
    if stale and verbose:
        print(f"note: the curve in {relative_path(report_folder(cfg))} is stale "
              f"({'; '.join(stale)}); `make curve` remakes it")
    return rows
