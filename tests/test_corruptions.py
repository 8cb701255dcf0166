"""Each corruption changes what it claims and nothing else, and repeats with its seed."""

from __future__ import annotations

import numpy as np
import pytest

from pco.config import SensorConfig
from pco.corruptions import Corruption, CorruptionError, corrupt, ring_index
from pco.data.lidar import Lidar, beam_elevations, procedural_drive
from pco.data.synthetic import DRIVES
from pco.data.scene import build_world
from pco.geometry import inverse

SENSOR = SensorConfig(azimuth_steps=512, range_noise=0.0, dropout=0.0)


@pytest.fixture(scope="module")
def drive():
    """Two scans of a simulated street (noise-free, no dropout) and their poses."""
    style, street = DRIVES["00"]
    poses, road = procedural_drive(style, 6, np.random.default_rng(3))
    world, _, _ = build_world(road, street, np.random.default_rng(4))
    lidar = Lidar(SENSOR, world)
    return [lidar.scan(poses, i, np.random.default_rng(i)) for i in (2, 3)], poses


def _rows(a):
    return {tuple(r) for r in np.asarray(a)}


def test_dropout_keeps_a_subset_of_the_points_at_the_asked_fraction(drive):
    scan = drive[0][0]
    out = corrupt(scan, "dropout", 0.6, seed=[0, 2])
    assert _rows(out) <= _rows(scan)
    assert abs(len(out) / len(scan) - 0.4) < 0.02


def test_range_noise_keeps_each_rays_direction_and_has_the_asked_sigma(drive):
    scan = drive[0][0]
    out = corrupt(scan, "noise", 0.1, seed=[0, 2])
    assert out.shape == scan.shape
    r, r2 = np.linalg.norm(scan[:, :3], axis=1), np.linalg.norm(out[:, :3], axis=1)
    cos = np.einsum("ij,ij->i", scan[:, :3], out[:, :3]) / (r * r2)
    assert np.all(cos > 1 - 1e-6)
    assert abs(np.std(r2 - r) - 0.1) < 0.005
    np.testing.assert_array_equal(out[:, 3], scan[:, 3])  # reflectance untouched


def test_fewer_beams_keep_whole_rings(drive):
    scan = drive[0][0]
    rings = ring_index(scan, SENSOR)
    # the simulator's rays: each point's ring is the beam it was cast on
    assert set(np.unique(rings)) <= set(range(64)) and len(np.unique(rings)) > 50
    for kept in (32, 16):
        out = corrupt(scan, "beams", kept, seed=0, sensor=SENSOR)
        left = ring_index(out, SENSOR)
        assert len(np.unique(left)) <= kept
        for ring in np.unique(left):  # a kept ring keeps every one of its points
            assert np.sum(left == ring) == np.sum(rings == ring)
    assert len(beam_elevations(SENSOR)) == 64


def test_fog_shortens_the_range_and_thins_far_returns_more(drive):
    scan = drive[0][0]
    out = corrupt(scan, "fog", 30.0, seed=1)
    kept = np.isin(np.arange(len(scan)), _kept_index(scan, out))
    r = np.linalg.norm(scan[:, :3], axis=1)
    assert r.max() > 30.0 and not kept[r > 30.0].any()
    near, far = r < 5, (r > 15) & (r < 30)
    assert kept[near].mean() > 0.8  # exp(-r/30) >= 0.85 within 5 m
    assert kept[far].mean() < 0.65  # exp(-15/30) = 0.61 beyond 15 m


def _kept_index(scan, out):
    """Where each row of ``out`` sits in ``scan`` (every row must be one of its rows)."""
    lookup = {tuple(r): i for i, r in enumerate(scan)}
    return np.array([lookup[tuple(r)] for r in out])


def test_motion_distortion_matches_the_simulators_own_swept_scan():
    """A point ahead fires at the scan's pose and stays; one behind fired half a frame
    earlier, so it is moved by about half the frame's motion."""
    style, street = DRIVES["00"]
    poses, road = procedural_drive(style, 6, np.random.default_rng(3))
    world, _, _ = build_world(road, street, np.random.default_rng(4))
    scan = Lidar(SENSOR, world).scan(poses, 2, np.random.default_rng(0))
    motion = inverse(poses[2]) @ poses[3]
    out = corrupt(scan, "motion", 1, seed=0, motion=motion)
    shift = np.linalg.norm(out[:, :3] - scan[:, :3], axis=1)
    speed = np.linalg.norm(motion[:3, 3])
    azimuth = np.arctan2(scan[:, 1], scan[:, 0])
    ahead, behind = np.abs(azimuth) < 0.1, np.abs(azimuth) > np.pi - 0.1
    assert shift[ahead].max() < 0.05 * speed + 1e-3
    assert abs(np.median(shift[behind]) - speed / 2) < 0.15 * speed
    np.testing.assert_array_equal(corrupt(scan, "motion", 0, seed=0), scan)


def test_a_seed_repeats_and_another_seed_differs(drive):
    scan = drive[0][0]
    for kind, level in (("noise", 0.2), ("dropout", 0.5), ("fog", 50.0)):
        a, b = corrupt(scan, kind, level, seed=[1, 7]), corrupt(scan, kind, level, seed=[1, 7])
        np.testing.assert_array_equal(a, b)
        assert not np.array_equal(a, corrupt(scan, kind, level, seed=[1, 8]))


@pytest.mark.parametrize("kind,level,message", [
    ("smoke", 1.0, "unknown"), ("dropout", 1.0, "out of range"), ("noise", -0.1, "out of range"),
    ("beams", 12.5, "out of range"), ("fog", 0.0, "out of range")])
def test_a_bad_corruption_is_named(kind, level, message):
    with pytest.raises(CorruptionError, match=message):
        Corruption(kind, level)


def test_beams_and_motion_say_what_they_need(drive):
    scan = drive[0][0]
    with pytest.raises(CorruptionError, match="sensor"):
        corrupt(scan, "beams", 32, seed=0)
    with pytest.raises(CorruptionError, match="motion"):
        corrupt(scan, "motion", 1, seed=0)
    with pytest.raises(CorruptionError, match="divide"):
        corrupt(scan, "beams", 24, seed=0, sensor=SENSOR)


def test_motion_distortion_is_the_inverse_of_the_interpolated_pose_of_each_column():
    from pco.corruptions import motion_distortion
    from pco.data.lidar import interpolate_poses
    from pco.geometry import from_6dof

    rng = np.random.default_rng(0)
    scan = np.c_[rng.normal(0, 20, (500, 3)), np.zeros(500)].astype(np.float32)
    motion = from_6dof(np.array([1.2, 0.1, 0.02, 0.01, 0.02, 0.08]))
    tau = -np.arctan2(scan[:, 1], scan[:, 0]) / (2 * np.pi)
    back = inverse(interpolate_poses(np.stack([np.eye(4), motion]), tau))
    want = np.einsum("nij,nj->ni", back[:, :3, :3], scan[:, :3].astype(float)) + back[:, :3, 3]
    np.testing.assert_allclose(motion_distortion(scan, motion)[:, :3], want, atol=1e-4)


def test_parse_reads_the_names_it_writes():
    from pco.corruptions import parse

    for c in (Corruption("noise", 0.1), Corruption("beams", 16), Corruption("motion", 1)):
        assert parse(c.name) == c
    with pytest.raises(CorruptionError, match="kind-level"):
        parse("noise")
