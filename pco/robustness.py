"""How each method breaks where LiDAR is weak: corruption curves (notebook 08).

Every corruption of ``pco.corruptions`` at every level of the profile's
``robustness`` section, on the test drives, for three methods:

    deeppco            DeepPCO trained on clean scans (the reproduction's run)
    deeppco augmented  DeepPCO trained with the corruptions as augmentation
                       (``deeppco_augmented``: half its training pairs corrupted)
    kiss-icp           KISS-ICP with its constant-velocity guess

as t_rel (Table I's translation RMSE, m) and the KITTI devkit t_err (%). Both
networks read the corrupted scans through their own encoded caches and KISS-ICP
reads the same corrupted points (``CorruptedSequence``: one seed per scan). Results
are cached per run, drive and level.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from pco.config import Config
from pco.corruptions import LEVELS, UNITS, Corruption, CorruptedSequence
from pco.data.kitti import KittiOdometry

METHODS = ("deeppco", "deeppco augmented", "kiss-icp")
#: the level of each kind that is the clean scan (where every curve starts)
CLEAN = {"noise": 0.0, "dropout": 0.0, "beams": 64, "fog": float("inf"), "motion": 0}


def levels(cfg: Config) -> list[Corruption]:
    """The study's corruptions, kind by kind in ``LEVELS`` order, at the profile's levels."""
    return [Corruption(kind, level) for kind in LEVELS
            for level in getattr(cfg.robustness, kind)]


def frame_count(cfg: Config, sequence: str) -> int:
    """Scans of ``sequence`` the study uses: ``robustness.icp_frames`` (0: all) for every
    method, so that the three curves score the same frames."""
    n = len(KittiOdometry(cfg.data_root, sequence))
    return min(n, cfg.robustness.icp_frames) if cfg.robustness.icp_frames else n


def network_metrics(cfg: Config, model, sequence: str, corruption: Corruption | None) -> dict:
    """t_rel, r_rel, t_err, r_err of DeepPCO (``model``) on the corrupted drive."""
    from pco.evaluate import evaluate_predictions
    from pco.experiments import predict_sequence

    kitti = KittiOdometry(cfg.data_root, sequence)
    n = frame_count(cfg, sequence)
    pred = predict_sequence(model, cfg, "deeppco", sequence, corruption=corruption)[:n - 1]
    m = evaluate_predictions(kitti.poses[:n], pred, Tr=kitti.Tr, lengths=cfg.eval.segment_lengths)
    return _scores(m)


def icp_metrics(cfg: Config, sequence: str, corruption: Corruption | None,
                progress: bool = False) -> dict:
    """The same metrics of KISS-ICP on the same corrupted scans (its frames per second too)."""
    from pco.baselines.icp import evaluate_icp, run_kiss_icp

    n = frame_count(cfg, sequence)
    kitti = KittiOdometry(cfg.data_root, sequence, frames=slice(0, n))
    scans = kitti if corruption is None else CorruptedSequence(kitti, corruption, cfg.sensor)
    stats = {}
    poses = run_kiss_icp(scans, voxel_size=cfg.eval.icp_voxel_size,
                         max_range=cfg.eval.icp_max_range, progress=progress, stats=stats)
    m = evaluate_icp(kitti, poses=poses, lengths=cfg.eval.segment_lengths)
    return {**_scores(m), "fps": stats["frames_per_s"]}


def _scores(m: dict) -> dict:
    return {k: float(m[k]) for k in ("t_rel_m", "r_rel_deg", "t_err_pct", "r_err_deg_per_100m")}


def _cached(path: Path, newer_than: float, compute) -> dict:
    """``compute()``, kept as JSON at ``path`` while it is newer than ``newer_than``."""
    if path.is_file() and path.stat().st_mtime >= newer_than:
        return json.loads(path.read_text())
    out = compute()
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(json.dumps(out))
    os.replace(tmp, path)
    return out


def study(cfg: Config, runs: dict[str, Path], progress: bool = False) -> list[dict]:
    """Table rows (kind, level, method, sequence, scores) of every corruption and level.

    ``runs``: ``{"deeppco": run_dir, "deeppco augmented": run_dir}``. Each row's
    ``level`` is the corruption's; the clean drive is each kind's ``CLEAN`` level.
    """
    from pco.experiments import data_mtime
    from pco.runs import load_model

    models, rows = {}, []
    corruptions = [None, *levels(cfg)]
    for sequence in cfg.robustness.sequences:
        data = data_mtime(cfg, [sequence])
        n = frame_count(cfg, sequence)
        for corruption in corruptions:
            name = "clean" if corruption is None else corruption.name
            scores = {}
            for method, run in runs.items():
                weights = Path(run) / "best.pt"

                def compute(method=method, run=run):
                    if method not in models:
                        models[method] = load_model(run)
                    return network_metrics(cfg, models[method], sequence, corruption)

                scores[method] = _cached(Path(run) / "robustness" / f"{sequence}-{n}-{name}.json",
                                         max(weights.stat().st_mtime, data), compute)
            scores["kiss-icp"] = _cached(
                cfg.runs_dir / "kiss-icp" / "robustness" /
                f"{Path(cfg.data_root).name}-{sequence}-{n}-{name}.json", data,
                lambda: icp_metrics(cfg, sequence, corruption, progress))
            kinds = LEVELS if corruption is None else [corruption.kind]
            for kind in kinds:  # the clean drive is the first point of every curve
                level = CLEAN[kind] if corruption is None else corruption.level
                for method in METHODS:
                    if method in scores:
                        rows.append({"kind": kind, "level": level, "unit": UNITS[kind],
                                     "method": method, "sequence": sequence, "frames": n,
                                     **scores[method]})
    return rows


def breaking_level(rows: list[dict], kind: str, factor: float = 2.0,
                   metric: str = "t_rel_m") -> dict:
    """method -> the mildest level of ``kind`` at which its ``metric`` (mean over the drives)
    is ``factor`` times its clean value or more (None: never, at the levels studied)."""
    out = {}
    order = sorted({r["level"] for r in rows if r["kind"] == kind},
                   key=lambda v: -v if kind in ("beams", "fog") else v)
    for method in dict.fromkeys(r["method"] for r in rows):
        mean = {level: np.mean([r[metric] for r in rows if r["kind"] == kind
                                and r["method"] == method and r["level"] == level])
                for level in order}
        clean = mean[order[0]]
        out[method] = next((lv for lv in order[1:] if mean[lv] >= factor * clean), None)
    return out
