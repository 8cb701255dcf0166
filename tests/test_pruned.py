"""data.cache_only: the scans of the drives KISS-ICP and the notebooks never read removed once
everything is written, their caches kept valid, the scans written again where a cache they lack
is asked for."""

from __future__ import annotations

import numpy as np
import pytest

from pco.config.profile import load_config, training_identity
from pco.data import (KittiError, KittiOdometry, cache_only_drives, ensure_dataset, prune_scans,
                      restore_scans)
from pco.report.plan import freed_estimate
from pco.report.pipeline import build_caches, keep_caches_only
from pco.training.costs import frame_counts
from pco.training.dataset import build_cache

FRAMES = 4


@pytest.fixture
def world(tmp_path, monkeypatch):
    """A tiny synthetic world: a training drive (00), a validation drive (10), a test drive (04,
    KISS-ICP's), one held-out drive (11) and one of an unseen style (30)."""
    monkeypatch.setenv("PCO_HOME", str(tmp_path))
    cfg = load_config("tiny", {
        "data.sequences": ["00", "04", "10"], "data.train": ["00"], "data.test": ["04"],
        "data.val": ["10"], "data.held_out": ["11"], "data.unseen": ["30"],
        "data.cache_only": True, "data.frames": FRAMES, "sensor.azimuth_steps": 256,
        "prior.sequences": ["04"], "robustness.sequences": ["04"],
        "data.synthetic_root": str(tmp_path / "world")})
    ensure_dataset(cfg, progress=False)
    return cfg


def _scans(cfg, seq):
    return sorted((cfg.data_root / "sequences" / seq / "velodyne").glob("*.bin"))


def test_pruned_drives_keep_their_caches_poses_and_count(world):
    cfg = world
    assert cache_only_drives(cfg) == ["00", "10", "11", "30"], "all but KISS-ICP's drive"
    before = {s: KittiOdometry(cfg.data_root, s) for s in ("11", "30")}
    scans = {s: [kitti[i] for i in range(FRAMES)] for s, kitti in before.items()}
    on_disk = sum(f.stat().st_size for s in ("11", "30") for f in _scans(cfg, s))
    assert freed_estimate(cfg, frame_counts(cfg)) == on_disk + sum(
        f.stat().st_size for s in ("00", "10") for f in _scans(cfg, s))
    cached = build_cache(cfg, "panoramic", ["11", "30"], workers=1)

    assert prune_scans(cfg, ["11", "30"]) == on_disk
    assert freed_estimate(cfg, frame_counts(cfg)) == sum(
        f.stat().st_size for s in ("00", "10") for f in _scans(cfg, s))
    for s in ("11", "30"):
        assert _scans(cfg, s) == []
        kitti = KittiOdometry(cfg.data_root, s)
        assert len(kitti) == FRAMES and kitti.pruned["scans"] == FRAMES
        assert np.array_equal(kitti.poses, before[s].poses)
        with pytest.raises(KittiError, match=f"sequence {s}: its scans were removed once encoded"):
            kitti[0]
    assert len(_scans(cfg, "04")) == FRAMES, "KISS-ICP's drive keeps its scans"
    ensure_dataset(cfg, progress=False)  # complete as pruned: nothing simulated again
    assert _scans(cfg, "11") == [] and _scans(cfg, "30") == []
    assert build_cache(cfg, "panoramic", ["11", "30"], workers=1) == cached, "the same keys"
    assert _scans(cfg, "11") == []
    assert prune_scans(cfg, ["11"]) == 0

    # a cache they lack: the scans come back first, as they were
    other = build_cache(cfg, "pointnet", ["11"], workers=1)["11"]
    back = KittiOdometry(cfg.data_root, "11")
    assert back.pruned is None and len(_scans(cfg, "11")) == FRAMES
    assert all(np.array_equal(back[i], scans["11"][i]) for i in range(FRAMES))
    assert other.is_file() and _scans(cfg, "30") == []
    assert restore_scans(cfg, "11") is False


def test_a_reproduction_prunes_at_its_end_and_finds_every_cache_again(world, capsys):
    cfg = world
    build_caches(cfg)
    keep_caches_only(cfg)
    assert "the scans of 00, 10, 11, 30 removed, their caches kept" in capsys.readouterr().out
    assert all(_scans(cfg, s) == [] for s in ("00", "10", "11", "30"))
    assert len(_scans(cfg, "04")) == FRAMES
    build_caches(cfg)  # every cache found under the recorded keys: nothing to restore
    keep_caches_only(cfg)
    assert _scans(cfg, "00") == [] and "removed" not in capsys.readouterr().out


def test_only_a_synthetic_world_with_the_option_prunes(world, shared_kitti):
    cfg = world
    keep = load_config("tiny", {**{k: getattr(cfg.data, k.split(".")[1]) for k in (
        "data.sequences", "data.train", "data.test", "data.val", "data.held_out",
        "data.unseen")}, "data.cache_only": False})
    assert cache_only_drives(keep) == []
    real = load_config("tiny", {"data.kitti_root": str(shared_kitti), "data.cache_only": True,
                                "data.sequences": ["00", "04", "08", "09", "10"],
                                "data.val": ["09"], "data.held_out": ["08"]})
    assert real.uses_real_kitti and cache_only_drives(real) == []
    with pytest.raises(KittiError, match="never removed"):
        prune_scans(real, ["08"])
    # which scans stay on disk decides no training: runs stay found
    assert training_identity(cfg.to_dict()) == training_identity(
        {**cfg.to_dict(), "data": {**cfg.to_dict()["data"], "cache_only": False}})


def test_a_broken_record_is_named(world):
    cfg = world
    prune_scans(cfg, ["30"])
    record = cfg.data_root / "sequences" / "30" / "velodyne" / ".pco-pruned.json"
    record.write_text("{}")
    with pytest.raises(KittiError, match=r"\.pco-pruned\.json: not a record of removed scans"):
        KittiOdometry(cfg.data_root, "30")
