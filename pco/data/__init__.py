"""Datasets in the KITTI odometry layout: the reader and the simulator that writes it.

Also here:

- ``corruptions``: the scan corruptions: noise, dropout, beams, fog, motion
- ``pruned``: drives kept only as their encoded caches (``data.cache_only``)
- ``seeds``: the per-scan seed rule the simulator, the cache and the corruptions share
"""

from __future__ import annotations

from pco.data.corruptions import (LEVELS, UNITS, CorruptedSequence, Corruption, CorruptionError,
                                  corrupt, motion_distortion, parse, ring_index, scan_seed)
from pco.data.kitti import KittiError, KittiOdometry
from pco.data.kitti_root import check_root
from pco.data.pruned import cache_only_drives, prune_scans, restore_scans, source_identity
from pco.data.seeds import sequence_key


def ensure_dataset(cfg, progress: bool | None = None):
    """The KITTI-layout folder of ``cfg``: real KITTI as given (``check_root``: KittiError
    naming what is missing), synthetic generated if missing.

    Generation is skipped per sequence when its scans and poses are complete,
    so this is cheap to call at the top of every notebook. ``progress``: the simulator's
    bar (default: on a terminal or in Jupyter).
    """
    root = cfg.data_root
    if cfg.uses_real_kitti:
        check_root(cfg)
        return root
    simulate_drives(cfg, cfg.drives, progress)
    return root


def simulate_drives(cfg, sequences, progress: bool | None = None) -> None:
    """Simulate those of ``sequences`` not complete yet, as ``cfg`` drives them (the training
    drives at ``data.train_speeds`` where it is set)."""
    from pco.data.synthetic import simulate

    widened = set(cfg.data.train) if cfg.data.train_speeds else set()
    for part, speeds in (([s for s in sequences if s not in widened], None),
                         ([s for s in sequences if s in widened], cfg.data.train_speeds or None)):
        if part:
            simulate(cfg.data_root, sequences=part, frames=cfg.data.frames, sensor=cfg.sensor,
                     seed=cfg.data.seed, progress=progress, speeds=speeds)


__all__ = [
    "KittiError", "KittiOdometry", "check_root", "ensure_dataset", "simulate_drives",
    "cache_only_drives", "prune_scans", "restore_scans", "source_identity", "LEVELS", "UNITS",
    "CorruptedSequence", "Corruption", "CorruptionError", "corrupt", "motion_distortion",
    "parse", "ring_index", "scan_seed", "sequence_key",
]
