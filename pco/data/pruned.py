"""Drives kept only as their encoded caches: ``data.cache_only``.

Every model reads a drive through its encoded caches (``pco.training.dataset.build_cache``,
the corrupted ones of notebook 08 included); only KISS-ICP and the notebooks read scans, and
only those of the test drives and of the studies' drives (``prior.sequences``,
``robustness.sequences``). Under ``data.cache_only`` a reproduction, once everything is
written, removes the scans of every other drive of a synthetic world: the training, validation,
held-out and unseen-style drives (quick: 5.0 GB of scans, against 1.4 GB for the caches of
every drive).

A pruned sequence keeps its poses, times and calibration, and its ``velodyne/`` a record
(``pco.data.kitti.PRUNED``) of how many scans it had and of the identity its caches are keyed
by (``source_identity``), so that every cache built before stays valid. Where a cache it does
not have is asked for (another encoding, a corruption), ``restore_scans`` writes the scans
again first: the simulator's draw of a drive depends on its parameters alone, so they come back
as they were. Real KITTI's scans are never removed.
"""

from __future__ import annotations

import json
import os

from pco.data.kitti import PRUNED, KittiError, KittiOdometry


def source_identity(root, sequence: str) -> dict:
    """What identifies the scans and poses of a sequence without reading them (what its
    caches' keys hash); a pruned sequence's, as recorded before its scans were removed."""
    return _identity(KittiOdometry(root, sequence))


def _identity(seq: KittiOdometry) -> dict:
    if seq.pruned is not None:
        return dict(seq.pruned["identity"])
    stats = [f.stat() for f in seq.files]
    poses = seq.root / "poses" / f"{seq.sequence}.txt"
    calib = seq.path / "calib.txt"
    return {"root": str(seq.root.resolve()), "sequence": seq.sequence, "scans": len(stats),
            "bytes": sum(s.st_size for s in stats),
            "newest_scan_ns": max(s.st_mtime_ns for s in stats),
            "poses": [poses.stat().st_size, poses.stat().st_mtime_ns] if poses.is_file() else None,
            "calib": [calib.stat().st_size, calib.stat().st_mtime_ns]}


def cache_only_drives(cfg) -> list[str]:
    """The drives whose scans ``data.cache_only`` removes once everything is written: those of
    a synthetic world that KISS-ICP and the notebooks never read (none on real KITTI, none
    without the option)."""
    if not cfg.data.cache_only or cfg.uses_real_kitti:
        return []
    read = {*cfg.data.test, *cfg.prior.sequences, *cfg.robustness.sequences}
    return [s for s in cfg.drives if s not in read]


def prune_scans(cfg, sequences) -> int:
    """Remove the scans of ``sequences`` (synthetic only), each after recording its identity;
    returns the bytes freed. The record is written before any scan goes, so an interrupted
    prune leaves a pruned sequence whose leftover scans the next prune removes."""
    if cfg.uses_real_kitti:
        raise KittiError("prune_scans: real KITTI's scans are never removed")
    freed = 0
    for sequence in sequences:
        seq = KittiOdometry(cfg.data_root, sequence)
        velodyne = seq.path / "velodyne"
        if seq.pruned is None:
            record = {"scans": len(seq.files), "identity": _identity(seq)}
            tmp = velodyne / f".{PRUNED}.tmp{os.getpid()}"
            tmp.write_text(json.dumps(record, indent=1))
            os.replace(tmp, velodyne / PRUNED)
        for scan in velodyne.glob("*.bin"):
            freed += scan.stat().st_size
            scan.unlink()
    return freed


def restore_scans(cfg, sequence: str, progress: bool | None = False) -> bool:
    """Write a pruned sequence's scans again (the simulator's same draw); False where the
    sequence has its scans. Its caches are keyed by the new files from then on."""
    from pco.data import simulate_drives

    seq = KittiOdometry(cfg.data_root, sequence)
    if seq.pruned is None:
        return False
    if cfg.uses_real_kitti:
        raise KittiError(f"sequence {seq.sequence}: real KITTI scans removed from "
                         f"{seq.path / 'velodyne'}; unpack them there again")
    (seq.path / "velodyne" / PRUNED).unlink()
    simulate_drives(cfg, [seq.sequence], progress=progress)
    return True
