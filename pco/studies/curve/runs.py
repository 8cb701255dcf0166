"""The curve's runs: each point and seed trained (or reused) and scored on the held-out
drives of the training styles, on the drives of unseen styles and on the stretch after its
pairs, the way the profile's report scores its runs (``pco.studies.held_out``)."""

from __future__ import annotations

import json
import time

import numpy as np

from pco.config.profile import Config
from pco.studies.curve.design import (MODEL, curve_config, finished, identity, run_folder,
                                      schedule, scored_drives, scoring_config, split_for, tails)


def _t_rel(truth: np.ndarray, pred: np.ndarray) -> float:
    from pco.evaluation.metrics import relative_rmse

    return float(relative_rmse(truth, pred)["t_rel_m"])


def mean_abs_bias(scores: dict) -> float:
    """The mean over the drives' halves of the absolute speed bias (%) in ``scores``
    (``pco.studies.held_out.summary``)."""
    return float(np.mean([abs(b[f"{half}_pct"]) for b in scores["bias"].values()
                          for half in ("first", "second")]))


def score_run(model, scfg: Config, drives: list[str], trained: np.ndarray) -> dict:
    """DeepPCO's output (Eq. 5), each sub-network's own translation and the mean-motion
    predictor of ``trained`` on each drive whole; one forward pass a drive for all heads."""
    import torch

    from pco.evaluation.experiments import SUBNETWORKS
    from pco.evaluation.predictions import predict_sequence
    from pco.studies.held_out import mean_motion_scores, scores_of

    heads = {s: predict_sequence(model, scfg, MODEL, s, heads=True) for s in drives}
    out = {"deeppco": scores_of(scfg, drives, lambda s: model.combine(
        torch.from_numpy(heads[s])).numpy())}
    for name, h in SUBNETWORKS.items():
        out[name] = scores_of(scfg, drives, lambda s, h=h: heads[s][h])
    out["mean_motion"] = mean_motion_scores(scfg, drives, trained)
    return out


def run_point(cfg: Config, n: int, seed: int, verbose: bool = True) -> dict:
    """Train one run of the curve (or reuse it) and score it: its row."""
    from pco.data import ensure_dataset
    from pco.evaluation.experiments import relative_targets
    from pco.evaluation.metrics import mean_motion_prediction
    from pco.evaluation.predictions import predict_sequence
    from pco.training.train import fit
    from pco.training.training_data import prepare_data

    row = finished(cfg, n, seed)
    if row is not None:
        return row
    ccfg, scfg = curve_config(cfg), scoring_config(cfg)
    epochs, steps, lr_step = schedule(cfg, n)
    ccfg.train.epochs, ccfg.train.lr_step, ccfg.train.seed = epochs, lr_step, seed
    prepare_data(ccfg, MODEL, ccfg.data.train, progress=False, validation=ccfg.data.val)
    ensure_dataset(scfg, progress=False)  # the scored drives, as the reproduction makes them
    lengths = {s: len(relative_targets(ccfg, s)) for s in ccfg.data.train}
    val = {s: len(relative_targets(ccfg, s)) for s in ccfg.data.val}
    split = split_for(cfg, n, lengths, val)
    folder = run_folder(cfg, n, seed)
    start = time.perf_counter()
    run = fit(ccfg, MODEL, run_dir=folder, split=split, max_steps=steps, checkpoints=False,
              progress=False, verbose=False)
    seconds = time.perf_counter() - start
    trained = np.concatenate([relative_targets(ccfg, s)[a:b] for s, a, b in split.train])
    row = {"pairs": n, "seed": seed, "epochs": epochs, "steps": epochs * steps,
           "best epoch": run.best_epoch, "seconds": round(seconds, 1)}
    seen = score_run(run.model, scfg, scored_drives(cfg), trained)
    row.update({name: s["t_rel_m"] for name, s in seen.items()})
    row["deeppco_bias"] = mean_abs_bias(seen["deeppco"])
    if cfg.unseen:
        unseen = score_run(run.model, scfg, cfg.unseen, trained)
        row["unseen_deeppco"] = unseen["deeppco"]["t_rel_m"]
        row["unseen_mean_motion"] = unseen["mean_motion"]["t_rel_m"]
        row["unseen_bias"] = mean_abs_bias(unseen["deeppco"])
    stretch = tails(cfg, split, lengths)
    if stretch:
        tail = np.concatenate([relative_targets(ccfg, s)[a:b] for s, a, b in stretch])
        pred = np.concatenate([predict_sequence(run.model, ccfg, MODEL, s)[a:b]
                               for s, a, b in stretch])
        row["tail_deeppco"] = _t_rel(tail, pred)
        row["tail_mean_motion"] = _t_rel(tail, mean_motion_prediction(trained, len(tail)))
    meta = json.loads((folder / "run.json").read_text())
    row["precision"] = meta.get("amp") or "float32"
    (folder / "curve.json").write_text(json.dumps({"identity": identity(cfg), "row": row},
                                                  indent=1))
    if verbose:
        print(f"pairs {n:>6} seed {seed}: {epochs} epochs x {steps} steps in {seconds:.0f} s, "
              f"held-out t_rel {row['deeppco']:.4f} m (mean motion {row['mean_motion']:.4f})"
              + (f", unseen styles {row['unseen_deeppco']:.4f} "
                 f"({row['unseen_mean_motion']:.4f})" if cfg.unseen else ""), flush=True)
    return row


def run_curve(cfg: Config, verbose: bool = True) -> list[dict]:
    """Every point and seed of ``cfg.curve`` (``run_point``), smallest first."""
    return [run_point(cfg, n, seed, verbose) for n in sorted(cfg.curve.pairs)
            for seed in cfg.curve.seeds]
