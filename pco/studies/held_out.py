"""Scores on whole held-out drives: each drive's own t_rel and r_rel, and their means.

``data.val`` (two drives in quick) picks each run's best epoch; two drives cannot tell
settings a few per cent apart (quick's recipe spans 0.110-0.139 m over five seeds on 08 and
09 alone). The synthetic world has more drives than KITTI's eleven, so a profile may name
more (``data.held_out``), never trained on nor chosen on, and every run is scored on all of
them whole: the mean over the drives of each drive's own error, the mean-motion predictor
scored the same way (docs/recipe.md, "Nine held-out drives").
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

#: the keys of these scores beside ``experiments.VALIDATION`` in the report's validation rows:
#: the drives of the training styles (``drives``) and those of unseen styles (``data.unseen``)
HELD_OUT = "held_out"
UNSEEN = "unseen"


def drives(cfg) -> list[str]:
    """The drives scored: ``data.val`` first, then ``data.held_out``'s that exist here."""
    return list(dict.fromkeys([*cfg.data.val, *cfg.held_out]))


def summary(each: dict[str, dict]) -> dict:
    """sequence -> metrics to their means, the per-drive t_rel (``drives``) and r_rel
    (``drives_r``) and, where the metrics hold it, each drive's forward-speed bias per half
    (``bias``, ``forward_bias``)."""
    out = {"t_rel_m": float(np.mean([m["t_rel_m"] for m in each.values()])),
           "r_rel_deg": float(np.mean([m["r_rel_deg"] for m in each.values()])),
           "drives": {s: round(float(m["t_rel_m"]), 5) for s, m in each.items()},
           # each drive's r_rel too: the claims pair runs over (seed, drive) in both metrics
           "drives_r": {s: round(float(m["r_rel_deg"]), 5) for s, m in each.items()}}
    if all("bias" in m for m in each.values()):
        out["bias"] = {s: {k: round(float(v), 5) for k, v in m["bias"].items()}
                       for s, m in each.items()}
    return out


def model_scores(cfg, model, model_name: str, sequences, head: int | None = None) -> dict:
    """``model`` (its head ``head`` of a DeepPCO, else its output) on each drive whole."""
    from pco.evaluation.predictions import predict_sequence

    return scores_of(cfg, sequences, lambda s: predict_sequence(model, cfg, model_name, s,
                                                              head=head))


def scores_of(cfg, sequences, predict) -> dict:
    """``predict(sequence)`` (N-1, 6) against each drive's ground truth, summarised."""
    from pco.evaluation.experiments import relative_targets
    from pco.evaluation.metrics import forward_bias, relative_rmse

    def scores(truth, prediction):
        return {**relative_rmse(truth, prediction), "bias": forward_bias(truth, prediction)}

    return summary({s: scores(relative_targets(cfg, s), predict(s)) for s in sequences})


def mean_motion_scores(cfg, sequences=None, trained=None) -> dict:
    """The mean-motion predictor (the mean of ``trained``, default the training pairs) on each
    drive whole: the floor."""
    from pco.evaluation.experiments import relative_targets, training_targets
    from pco.evaluation.metrics import forward_bias, mean_motion_prediction, relative_rmse

    mean, each = training_targets(cfg) if trained is None else trained, {}
    for s in sequences or drives(cfg):
        truth = relative_targets(cfg, s)
        guess = mean_motion_prediction(mean, len(truth))
        each[s] = {**relative_rmse(truth, guess), "bias": forward_bias(truth, guess)}
    return summary(each)


def evaluate_held_out(cfg, model_name: str, run_dir: Path, key: str = HELD_OUT) -> dict:
    """A run's scores on ``drives(cfg)`` (``key`` ``UNSEEN``: on ``cfg.unseen``); a
    sub-network's name on a DeepPCO run scores that head's own output (Table II). Cached in
    the run folder for the same drives, newer than the weights and the data."""
    from pco.evaluation.experiments import SUBNETWORKS, write_json
    from pco.evaluation.predictions import data_mtime, run_prediction

    run_dir = Path(run_dir)
    trained = json.loads((run_dir / "run.json").read_text()).get("model", model_name)
    head = SUBNETWORKS.get(model_name) if trained == "deeppco" else None
    cached = run_dir / f"eval-{key}{'' if head is None else '-' + model_name}.json"
    sequences = cfg.unseen if key == UNSEEN else drives(cfg)
    newer = max((run_dir / "best.pt").stat().st_mtime, data_mtime(cfg, sequences))
    if cached.is_file() and cached.stat().st_mtime >= newer:
        scores = json.loads(cached.read_text())
        if (list(scores.get("drives", {})) == sequences and "bias" in scores
                and "drives_r" in scores):
            return scores
    scores = scores_of(cfg, sequences, lambda s: run_prediction(cfg, run_dir, trained, s, head))
    write_json(cached, scores)
    return scores
