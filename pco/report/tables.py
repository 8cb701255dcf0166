"""The report's tables: Table I-III and the KITTI metric beside the paper's, Table I on the
validation set and its held-out drives, the test drives' halves and every drive's motion and coverage (the
formatting is ``pco.tables``)."""

from __future__ import annotations

from pathlib import Path


def write_tables(cfg, out: Path, results: dict, table2: dict, icp: dict, mean_motion: dict,
                 validation: dict | None = None) -> dict:
    """Every table as Markdown + CSV, ours beside the paper's; returns name -> DataFrame.

    ``table2`` holds every DeepPCO seed (``"deeppco"``) and its two heads; Table I shows
    DeepPCO's first seed like every other model's single run, and the mean of its seeds.
    ``validation``: model -> [per seed {"val": metrics, "held_out": means}], Table I on the
    validation set (and each held-out drive's, ``held_out_drives``).
    """
    from pco import paper
    from pco.ablations import mean_results
    from pco.claims import claims_table
    from pco.evaluate import COLLAPSE_RATIO
    from pco.held_out import HELD_OUT
    from pco.tables import mark_collapsed, metrics_table, table_i, write_table

    label = lambda r: {paper.DISPLAY.get(k, k): v for k, v in r.items()}  # noqa: E731
    n_seeds = len(table2["deeppco"])
    seeds_label = f"DeepPCO, mean of {n_seeds} seeds"
    every = ("t_rel_m", "t_rmse_m", "t_axes_m", "r_rel_deg", "t_spread_ratio", "t_err_pct",
             "r_err_deg_per_100m", "r_err_deg_per_m", "n_segments")
    mean_deeppco = mean_results({"deeppco": table2["deeppco"]}, cfg.data.test, every)["deeppco"]
    rows_i = {**label(results), seeds_label: mean_deeppco, **label({"mean_motion": mean_motion})}
    tables = {
        # a trained model whose prediction barely moves is named in its row
        "table_i": mark_collapsed(table_i(rows_i), rows_i, COLLAPSE_RATIO,
                                  constant=(paper.DISPLAY["mean_motion"],)),
        "table_i_paper": metrics_table(label(paper.TABLE_I)),
        "table_ii": metrics_table(label(mean_results(
            {m: table2[m] for m in ("translation_subnet", "flownet_subnet")}))),
        "table_ii_paper": metrics_table(label(paper.TABLE_II_MEAN)),
        "table_iii": table_iii(table2),
        "table_iii_paper": metrics_table(label(paper.TABLE_III)),
        "kitti_metric": metrics_table(
            {**label({"deeppco": results["deeppco"]}), seeds_label: mean_deeppco,
             **label({"kiss_icp": icp, "mean_motion": mean_motion})},
            ("t_err_pct", "r_err_deg_per_100m", "r_err_deg_per_m", "n_segments")),
        "kitti_metric_paper": metrics_table(label(paper.KITTI_04),
                                            ("t_err_pct", "r_err_deg_per_100m", "r_err_deg_per_m")),
    }
    tables["claims"] = claims_table(results, table2, cfg.data.test)
    if validation:
        tables["table_i_validation"] = validation_table(validation, seeds_label)
        if HELD_OUT in validation["mean_motion"][0]:
            tables["held_out_drives"] = held_out_drives_table(validation, seeds_label)
    tables["test_drive_halves"] = halves_table(cfg, results["deeppco"])
    tables["drives"] = drives_table(cfg)
    for seeds_model in ("translation_subnet", "flownet_subnet"):
        runs = {f"seed {s}": r for s, r in zip(cfg.train.seeds, table2[seeds_model])}
        tables[f"table_ii_runs_{seeds_model}"] = metrics_table(runs)
    for name, df in tables.items():
        write_table(df, out / "tables" / name)
    return tables


def table_iii(table2: dict):
    """Table III as the paper built it: the single-branch design (mean of its seeds) against
    the two-branch row made of Table II's runs (translation from the Translation
    sub-network, orientation from the FlowNet one: what DeepPCO outputs, Eq. 5)."""
    from pco import ablations

    two = [{seq: {"t_rel_m": t[seq]["t_rel_m"], "r_rel_deg": f[seq]["r_rel_deg"]} for seq in t}
           for t, f in zip(table2["translation_subnet"], table2["flownet_subnet"])]
    single = table2["deeppco_single_branch"]
    return ablations.table_iii(
        {"deeppco_single_branch": single, "deeppco": two},
        labels={"deeppco_single_branch": f"Single branch FC, mean of {len(single)} seeds",
                "deeppco": f"Two branches FC (Table II's runs), mean of {len(two)} seeds"})


def validation_table(validation: dict, seeds_label: str):
    """Table I on the validation set, each model against the mean-motion predictor.

    ``validation``: model -> [per seed {"val": metrics, "held_out": means}]; DeepPCO gives
    its first seed and the mean of its seeds. ``val`` pools the pairs of ``data.val`` (or of
    the tails); ``held_out``, where a profile names more drives (``pco.held_out``), is the
    mean over them and ``data.val`` of each drive's own t_rel. The columns ``... vs mean
    motion (%)`` are what the profile's choices are judged by (negative: below the floor).
    """
    import numpy as np
    import pandas as pd

    from pco import paper
    from pco.ablations import mean_results
    from pco.held_out import HELD_OUT
    from pco.tables import TABLE_I

    def mean(per_seed):
        out = mean_results({"m": per_seed}, sequences=["val"], metrics=TABLE_I)["m"]["val"]
        if HELD_OUT in per_seed[0]:
            out[HELD_OUT] = {k: float(np.mean([r[HELD_OUT][k] for r in per_seed]))
                             for k in ("t_rel_m", "r_rel_deg")}
        return out

    rows = {}
    for model, per_seed in validation.items():
        if model == "deeppco":
            rows["DeepPCO"] = {**per_seed[0]["val"], HELD_OUT: per_seed[0].get(HELD_OUT)}
            rows[seeds_label] = mean(per_seed)
        else:
            label = paper.DISPLAY.get(model, model)
            rows[label if len(per_seed) == 1 else f"{label}, mean of {len(per_seed)} seeds"] = (
                mean(per_seed))
    floor = mean(validation["mean_motion"])
    table = {}
    for name, r in rows.items():
        table[name] = {"val: t_rel (m)": r["t_rel_m"], "val: t RMSE Euclidean (m)": r["t_rmse_m"],
                       "val: r_rel (deg)": r["r_rel_deg"],
                       "t_rel vs mean motion (%)": 100.0 * (r["t_rel_m"] / floor["t_rel_m"] - 1)}
        if r.get(HELD_OUT):
            h, f = r[HELD_OUT], floor[HELD_OUT]
            table[name].update({"held out: t_rel (m)": h["t_rel_m"],
                                "held out: r_rel (deg)": h["r_rel_deg"],
                                "held out vs mean motion (%)": 100.0 * (h["t_rel_m"] / f["t_rel_m"]
                                                                        - 1.0)})
    df = pd.DataFrame(table).T
    df.index.name = "model"
    return df


def held_out_drives_table(validation: dict, seeds_label: str):
    """Each drive of the validation table's ``held out`` columns: t_rel (m) of each model
    (mean of its seeds) and of the mean-motion predictor, so that one hard drive shows."""
    import numpy as np
    import pandas as pd

    from pco import paper
    from pco.held_out import HELD_OUT

    rows = {}
    for model, per_seed in validation.items():
        label = paper.DISPLAY.get(model, model)
        if model == "deeppco":
            label = seeds_label
        elif len(per_seed) > 1:
            label = f"{label}, mean of {len(per_seed)} seeds"
        drives = per_seed[0][HELD_OUT]["drives"]
        rows[label] = {s: float(np.mean([r[HELD_OUT]["drives"][s] for r in per_seed]))
                       for s in drives}
    df = pd.DataFrame(rows).T
    df.index.name = "t_rel (m) on"
    return df


def _coverage(cfg, sequence: str):
    """Per scan, the fraction of panorama pixels that hold a return (the encoded cache)."""
    import numpy as np

    from pco.dataset import open_cache

    return (np.asarray(open_cache(cfg, sequence, "panoramic")[0]) > 0).mean(axis=(1, 2))


def halves_table(cfg, result: dict):
    """DeepPCO (first seed) on each half of each test drive: t_rel, the bias of its forward
    motion and the true forward motion (m per frame), and the panorama coverage there."""
    import numpy as np
    import pandas as pd

    from pco.experiments import relative_targets
    from pco.geometry import relative_poses, to_6dof

    rows = {}
    for seq in cfg.data.test:
        truth = relative_targets(cfg, seq)
        pred = to_6dof(relative_poses(result[seq]["poses"]))
        filled = _coverage(cfg, seq)
        n = len(truth) // 2
        for half, part in (("first half", slice(0, n)), ("second half", slice(n, None))):
            err = pred[part, :3] - truth[part, :3]
            rows[f"{seq}: {half}"] = {
                "t_rel (m)": float(np.sqrt(np.mean(err ** 2))),
                "forward bias (m)": float(err[:, 0].mean()),
                "forward motion (m/frame)": float(truth[part, 0].mean()),
                "pixels with a return (%)": 100.0 * float(filled[part].mean())}
    df = pd.DataFrame(rows).T
    df.index.name = "DeepPCO on"
    return df


def drives_table(cfg):
    """Every drive's forward motion (m per frame) and panorama coverage: what the test drives
    share with the training drives and what they do not."""
    import pandas as pd

    from pco.experiments import relative_targets

    rows = {}
    for seq in cfg.drives:
        motion = relative_targets(cfg, seq)[:, 0]
        filled = _coverage(cfg, seq)
        split = ("test" if seq in cfg.data.test else "held out" if seq in cfg.data.val
                 else "held out, scored only" if seq in cfg.held_out else "train")
        rows[seq] = {"split": split,
                     "forward motion (m/frame)": float(motion.mean()),
                     "min pixels with a return (%)": 100.0 * float(filled.min()),
                     "mean pixels with a return (%)": 100.0 * float(filled.mean())}
    df = pd.DataFrame(rows).T
    df.index.name = "sequence"
    return df
