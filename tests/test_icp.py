"""pco.evaluation.icp: KISS-ICP recovers known motion and is scored like the networks."""

from __future__ import annotations

import numpy as np
import pytest

from pco.data.kitti import (KittiOdometry, velodyne_to_camera, write_calib, write_poses,
                            write_scan)
from pco.evaluation import IcpError, evaluate_icp, run_kiss_icp
from pco.evaluation.metrics import kitti_metrics, relative_rmse
from pco.geometry import from_6dof, integrate, inverse, relative_poses, to_6dof, transform_points


def box_faces(rng, lo, hi, n):
    """n points uniformly on the faces of the axis-aligned box [lo, hi], by area."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    size = hi - lo
    areas = np.repeat([size[1] * size[2], size[0] * size[2], size[0] * size[1]], 2)
    face = rng.choice(6, size=n, p=areas / areas.sum())
    p = lo + rng.random((n, 3)) * size
    axis = face // 2
    p[np.arange(n), axis] = np.where(face % 2 == 0, lo[axis], hi[axis])
    return p


def street(rng):
    """A ground slab, facades with random setbacks on both sides, parked cars and poles."""
    boxes = [((-30, -20, -1.9), (90, 20, -1.7))]
    for side in (-1, 1):
        x = -30.0
        while x < 90:  # setbacks give faces across the driving direction, which fix x
            w, d, h = rng.uniform(4, 12), rng.uniform(9, 14), rng.uniform(4, 12)
            y = sorted([side * d, side * (d + 6)])
            boxes.append(((x, y[0], -1.7), (x + w, y[1], h)))
            x += w + rng.uniform(0, 3)
    for _ in range(40):
        x, y = rng.uniform(-30, 90), rng.choice([-1, 1]) * rng.uniform(4, 8)
        size = (rng.uniform(3.5, 4.5), 1.8, 1.5) if rng.random() < 0.7 else (0.3, 0.3, 4.0)
        boxes.append(((x, y, -1.7), (x + size[0], y + size[1], -1.7 + size[2])))
    return boxes


def drive(n_frames=10, n_points=30000, max_range=50.0, seed=0):
    """Scans of the street seen from poses 1 m apart turning 0.5 deg a frame, freshly sampled."""
    rng = np.random.default_rng(seed)
    boxes = street(rng)
    area = np.array([np.prod(h - l) * np.sum(1 / np.maximum(h - l, 1e-9)) * 2
                     for l, h in (np.array(b, float) for b in boxes)])
    counts = np.maximum(1, n_points * area / area.sum()).astype(int)
    gt = integrate(from_6dof(np.tile([1.0, 0, 0, 0, 0, np.radians(0.5)], (n_frames - 1, 1))))
    scans = []
    for T in gt:
        world = np.concatenate([box_faces(rng, lo, hi, c) for (lo, hi), c in zip(boxes, counts)])
        local = transform_points(inverse(T), world)
        r = np.linalg.norm(local, axis=1)
        local = local[(r > 1.0) & (r < max_range)]
        scans.append(np.c_[local, np.zeros(len(local))].astype(np.float32))
    return scans, gt


@pytest.fixture(scope="module")
def street_drive():
    return drive()


def test_kiss_icp_recovers_a_known_drive(street_drive):
    scans, gt = street_drive
    stats = {}
    est = run_kiss_icp(scans, voxel_size=1.0, max_range=50.0, progress=False, stats=stats)
    assert est.shape == (len(scans), 4, 4)
    np.testing.assert_allclose(est[0], np.eye(4))
    rmse = relative_rmse(to_6dof(relative_poses(gt)), to_6dof(relative_poses(est)))
    assert rmse["t_rel_m"] < 0.05 and rmse["r_rel_deg"] < 0.1
    m = kitti_metrics(gt, est, lengths=(4.0, 8.0))
    assert m["n_segments"] > 0 and np.isfinite(m["t_err_pct"]) and m["t_err_pct"] < 5.0
    assert stats["frames_per_s"] > 0


def test_kiss_icp_rejects_bad_scans_and_settings():
    with pytest.raises(IcpError, match=r"scans scan 1: expected \(M, 3\+\) points"):
        run_kiss_icp([np.random.default_rng(0).random((100, 4)), np.zeros((0, 4))], progress=False)
    with pytest.raises(IcpError, match="no point left above min_z 1.0 m"):
        run_kiss_icp([np.zeros((10, 3))], min_z=1.0, progress=False)
    with pytest.raises(IcpError, match="voxel_size -1"):
        run_kiss_icp([np.zeros((10, 3))], voxel_size=-1, progress=False)
    with pytest.raises(IcpError, match="max_range 5"):
        run_kiss_icp([np.zeros((10, 3))], max_range=5.0, min_range=10.0, progress=False)


def write_sequence(root, scans, poses_velo, Tr, seq="04"):
    """A KITTI-layout folder holding the drive, read back through KittiOdometry."""
    for i, scan in enumerate(scans):
        write_scan(root / "sequences" / seq / "velodyne" / f"{i:06d}.bin", scan)
    write_calib(root / "sequences" / seq / "calib.txt", {"Tr": Tr})
    write_poses(root / "poses" / f"{seq}.txt", velodyne_to_camera(poses_velo, Tr))
    return KittiOdometry(root, seq)


def test_evaluate_icp_scores_like_a_network(street_drive, tmp_path):
    scans, gt = street_drive
    Tr = from_6dof(np.array([0.27, 0.0, -0.08, -np.pi / 2, 0.0, -np.pi / 2]))  # KITTI-like
    start = from_6dof(np.array([10.0, 5.0, 0, 0, 0, 1.0]))  # the drive need not start at I
    seq = write_sequence(tmp_path, scans, start @ gt, Tr)
    m = evaluate_icp(seq, lengths=(4.0, 8.0), voxel_size=1.0, max_range=50.0, progress=False)
    assert m["kitti_frame"] == "camera" and m["n_segments"] > 0
    assert m["t_rel_m"] < 0.05 and m["ate_rmse_m"] < 0.5 and m["frames_per_s"] > 0
    np.testing.assert_allclose(m["poses"][0], seq.poses[0], atol=1e-6)
    with pytest.raises(IcpError, match="does not match the ground truth"):
        evaluate_icp(seq, poses=gt[:-1])


def test_kiss_icp_on_the_tiny_synthetic_drive(request):
    pytest.importorskip("pco.data.synthetic", reason="the LiDAR simulator is not in this checkout")
    seq = KittiOdometry(request.getfixturevalue("tiny_root"), "04")
    length = float(np.linalg.norm(np.diff(seq.poses[:, :3, 3], axis=0), axis=1).sum())
    # without the flat road (see run_kiss_icp's min_z); segments of 1/4 and 1/2 of the drive
    m = evaluate_icp(seq, lengths=(length / 4, length / 2), min_z=-1.4, progress=False)
    assert m["t_rel_m"] < 0.1 and m["r_rel_deg"] < 0.2
    assert m["n_segments"] > 0 and np.isfinite(m["t_err_pct"]) and m["t_err_pct"] < 20


def uneven_drive():
    """The street seen with uneven steps (0.5 to 3 m, turns of 0 to 4 deg): constant velocity
    is the wrong guess at every frame."""
    steps = np.array([[1.0, 0.0], [3.0, 4.0], [0.5, -2.0], [2.5, 0.0], [0.8, 3.0], [3.0, -3.0],
                      [1.0, 0.0], [2.8, 2.0], [0.5, 0.0]])
    gt = integrate(from_6dof(np.c_[steps[:, :1], np.zeros((len(steps), 4)),
                                   np.radians(steps[:, 1:])]))
    rng = np.random.default_rng(1)
    boxes = street(rng)
    scans = []
    for T in gt:
        world = np.concatenate([box_faces(rng, lo, hi, 1500) for lo, hi in boxes])
        local = transform_points(inverse(T), world)
        r = np.linalg.norm(local, axis=1)
        local = local[(r > 1.0) & (r < 50.0)]
        scans.append(np.c_[local, np.zeros(len(local))].astype(np.float32))
    return scans, gt


def _errors(gt, est):
    rel_gt, rel_est = relative_poses(gt), relative_poses(est)
    err = inverse(rel_gt) @ rel_est
    return np.linalg.norm(err[:, :3, 3], axis=1)


def test_a_ground_truth_guess_gives_kiss_icp_at_least_its_own_accuracy():
    scans, gt = uneven_drive()
    options = dict(voxel_size=1.0, max_range=50.0, progress=False)
    own = _errors(gt, run_kiss_icp(scans, **options))
    guided = _errors(gt, run_kiss_icp(scans, guesses=relative_poses(gt), **options))
    assert guided.max() <= own.max() + 0.01 and guided.mean() <= own.mean() + 0.005
    assert guided.max() < 0.05  # every frame registered within 5 cm
    # the guess is what ICP starts from: one 8 m to the side ends in a wrong local minimum
    wrong = relative_poses(gt).copy()
    wrong[:, 1, 3] += 8.0
    assert _errors(gt, run_kiss_icp(scans, guesses=wrong, **options)).min() > 1.0


def test_guesses_of_the_wrong_shape_are_refused_and_nearly_orthogonal_ones_taken(street_drive):
    scans, gt = street_drive
    # rotations 1e-12 off orthogonal (poses read back from text) abort Sophus unless fixed
    guesses = relative_poses(gt) + 1e-12 * np.random.default_rng(0).normal(size=(len(gt) - 1, 4, 4))
    est = run_kiss_icp(scans[:4], guesses=guesses[:3], voxel_size=1.0, max_range=50.0,
                       progress=False)
    assert np.isfinite(est).all()
    with pytest.raises(IcpError, match=r"guesses: shape \(3, 4, 4\)"):
        run_kiss_icp(scans, guesses=np.tile(np.eye(4), (3, 1, 1)), progress=False)


def test_kiss_icp_jobs_run_longest_first_answer_in_order_and_keep_what_they_are_told(
        street_drive, tmp_path, monkeypatch):
    import os

    from pco.evaluation import icp

    scans, gt = street_drive
    write_sequence(tmp_path, scans[:6], gt[:6], np.eye(4))
    job = {"root": str(tmp_path), "sequence": "04", "voxel_size": 1.0, "max_range": 50.0}
    keep = tmp_path / "kept" / "04-6.txt"
    jobs = [{**job, "frames": slice(0, 3)}, {**job, "frames": slice(None, None, 2)},
            {**job, "frames": slice(0, 6), "keep": keep}]
    assert icp.longest_first(jobs) == [2, 0, 1]  # 6 scans, then 3 and 3 in their order
    out = icp.run_kiss_icp_jobs(jobs)  # two processes
    assert [len(p) for p, _ in out] == [3, 3, 6]
    # each job is KISS-ICP on its frames (one thread: the same numbers as here)
    one = dict(voxel_size=1.0, max_range=50.0, threads=1, progress=False)
    np.testing.assert_allclose(out[2][0], run_kiss_icp(scans[:6], **one), atol=1e-9)
    np.testing.assert_allclose(out[1][0], run_kiss_icp(scans[:6:2], **one), atol=1e-9)
    assert np.abs(out[1][0][1, :3, 3] - gt[2, :3, 3]).max() < 0.2  # every 2nd scan: 2 m steps
    assert all(stats["frames_per_s"] > 0 for _, stats in out)
    assert keep.is_file() and keep.with_suffix(".json").is_file()  # only the job told to

    ran = []
    monkeypatch.setattr(icp, "_icp_job", lambda j: ran.append(j["frames"]) or (
        np.tile(np.eye(4), (3, 1, 1)), {"frames_per_s": 1.0}))
    again = icp.run_kiss_icp_jobs(jobs, workers=1)
    assert ran == [slice(0, 3), slice(None, None, 2)]  # the kept one is read, not run
    np.testing.assert_allclose(again[2][0], out[2][0], atol=1e-8)
    assert again[2][1] == {"frames_per_s": pytest.approx(out[2][1]["frames_per_s"])}
    scan = tmp_path / "sequences" / "04" / "velodyne" / "000005.bin"
    older = scan.stat().st_mtime - 10
    os.utime(keep, (older, older))  # a scan newer than the kept poses: they are stale
    ran.clear()
    icp.run_kiss_icp_jobs(jobs, workers=1)
    assert ran == [slice(0, 6), slice(0, 3), slice(None, None, 2)]
    assert len(icp.kept_run(jobs[2])[0]) == 3  # and what ran then is kept


def test_a_kept_run_of_more_scans_serves_a_run_of_its_first_ones(street_drive, tmp_path,
                                                                   monkeypatch):
    import os

    from pco.evaluation import icp

    scans, gt = street_drive
    write_sequence(tmp_path, scans[:6], gt[:6], np.eye(4))
    job = {"root": str(tmp_path), "sequence": "04", "voxel_size": 1.0, "max_range": 50.0}
    folder = tmp_path / "kept"
    longer = {**job, "frames": slice(0, 6), "keep": folder / "synthetic-04-6.txt"}
    (whole, stats), = icp.run_kiss_icp_jobs([longer], workers=1)
    # KISS-ICP is causal: its first 4 poses over 6 scans are those of a run over 4 (to the
    # last bits of a double)
    one = dict(voxel_size=1.0, max_range=50.0, threads=1, progress=False)
    np.testing.assert_allclose(whole[:4], run_kiss_icp(scans[:4], **one), rtol=0, atol=1e-12)
    ran = []
    monkeypatch.setattr(icp, "_icp_job", lambda j: ran.append(j["frames"]) or (
        np.tile(np.eye(4), (j["frames"].stop, 1, 1)), {"frames_per_s": 1.0}))
    shorter = {**job, "frames": slice(0, 4), "keep": folder / "synthetic-04-4.txt"}
    (poses, kept_stats), = icp.run_kiss_icp_jobs([shorter], workers=1)
    assert ran == [] and len(poses) == 4  # read from the 6-scan run, not run again
    np.testing.assert_allclose(poses, whole[:4], atol=1e-8)
    assert kept_stats["frames_per_s"] == pytest.approx(stats["frames_per_s"])
    # a run of fewer scans, another drive's, or a stale one does not serve
    for name in ("synthetic-04-3.txt", "synthetic-040-8.txt", "other-04-8.txt"):
        (folder / name).write_text("")
    assert [p.name for p in icp._longer_runs(shorter["keep"])] == ["synthetic-04-6.txt"]
    older = (tmp_path / "sequences" / "04" / "velodyne" / "000005.bin").stat().st_mtime - 10
    os.utime(longer["keep"], (older, older))
    icp.run_kiss_icp_jobs([shorter], workers=1)
    assert ran == [slice(0, 4)]


def street_scan(rng, boxes, pose, per_box=1500, max_range=50.0):
    """A fresh sample of the street's faces seen from ``pose``, (M, 3) in the sensor frame."""
    world = np.concatenate([box_faces(rng, lo, hi, per_box) for lo, hi in boxes])
    local = transform_points(inverse(pose), world)
    r = np.linalg.norm(local, axis=1)
    return local[(r > 1.0) & (r < max_range)]


@pytest.fixture(scope="module")
def standing_pair():
    """Two scans of the street from the same place: the car has stopped."""
    rng = np.random.default_rng(0)
    boxes = street(rng)
    return street_scan(rng, boxes, np.eye(4)), street_scan(rng, boxes, np.eye(4))


def _register_pair(pair, moving: float, learned: np.ndarray, fit: str):
    """The two-guess odometry on ``pair``, ``moving`` m a scan forward before the second
    (its constant-velocity guess) and DeepPCO's guess ``learned``: (pose, kept)."""
    from pco.evaluation.guesses import TwoGuess, two_guess_kiss_icp
    from pco.evaluation.icp import _config

    odometry = two_guess_kiss_icp(_config(1.0, 50.0, 0.0, 1), TwoGuess(fit=fit))
    odometry.register_frame(pair[0], np.array([]))
    odometry.last_delta = from_6dof(np.array([moving, 0, 0, 0, 0, 0]))
    odometry.register_frame(pair[1], np.array([]), learned)
    assert odometry.tried == 1
    return odometry.last_pose, odometry.kept


@pytest.mark.parametrize("fit", ["inliers", "cost"])
def test_two_guesses_keep_the_registration_that_fits_the_map(standing_pair, fit):
    from pco.evaluation.icp import run_kiss_icp as run

    # a stop after 12 m a scan (dropped scans at speed): constant velocity guesses 12 m
    # ahead, beyond KISS-ICP's first correspondence distance (3 x 2 m), and ICP from there
    # ends metres off; DeepPCO's guess is 0.3 m off
    plain = run(standing_pair, voxel_size=1.0, max_range=50.0, progress=False,
                guesses=np.array([from_6dof(np.array([12.0, 0, 0, 0, 0, 0]))]))
    assert np.linalg.norm(plain[1, :3, 3]) > 5.0  # what constant velocity alone would give
    close = from_6dof(np.array([0.3, 0.15, 0, 0, 0, np.radians(1.0)]))
    pose, kept = _register_pair(standing_pair, 12.0, close, fit)
    assert kept == 1 and np.linalg.norm(pose[:3, 3]) < 0.1
    # standing still before (constant velocity right) and DeepPCO's guess 12 m off: kept is
    # constant velocity's registration
    far = from_6dof(np.array([12.0, 6.0, 0, 0, 0, 0]))
    pose, kept = _register_pair(standing_pair, 0.0, far, fit)
    assert kept == 0 and np.linalg.norm(pose[:3, 3]) < 0.1


def test_a_floor_skips_the_learned_registration_where_constant_velocity_already_fits(
        standing_pair):
    from pco.evaluation.guesses import TwoGuess, two_guess_kiss_icp
    from pco.evaluation.icp import _config

    def second(moving: float, floor):
        odometry = two_guess_kiss_icp(_config(1.0, 50.0, 0.0, 1), TwoGuess(floor=floor))
        odometry.register_frame(standing_pair[0], np.array([]))
        odometry.last_delta = from_6dof(np.array([moving, 0, 0, 0, 0, 0]))
        odometry.register_frame(standing_pair[1], np.array([]),
                                from_6dof(np.array([0.3, 0.15, 0, 0, 0, 0])))
        return odometry

    # standing still, constant velocity right: its registration fits (nearly every point an
    # inlier), so a floor below that fit skips the second ICP, and no floor runs it
    still = second(0.0, None)
    (own, kept), = still.fits
    assert own > 0.9 and still.tried == 1 and not kept
    skipped = second(0.0, own - 0.01)
    assert skipped.tried == 0 and skipped.fits == [(own, False)]
    np.testing.assert_allclose(skipped.last_pose, still.last_pose, atol=1e-9)
    # after a 12 m guess constant velocity's registration fits badly: under the same floor the
    # learned guess is tried and kept
    stopped = second(12.0, own - 0.01)
    assert stopped.fits[0][0] < own - 0.01 and stopped.tried == 1 and stopped.kept == 1
    assert np.linalg.norm(stopped.last_pose[:3, 3]) < 0.1


def test_map_fit_scores_inliers_and_the_robust_cost_by_hand():
    from scipy.spatial import cKDTree

    from pco.evaluation.guesses import map_fit, model_error

    tree = cKDTree(np.array([[0.0, 0, 0], [10.0, 0, 0], [20.0, 0, 0]]))
    points = np.array([[0.1, 0, 0], [10.4, 0, 0], [26.0, 0, 0]])  # 0.1, 0.4 and 6 m off
    sigma = 0.5
    assert map_fit(points, np.eye(4), tree, sigma, "inliers") == pytest.approx(2 / 3)
    # r^2 / (sigma + r^2) within 3 sigma (1.5 m), 1 beyond
    cost = (0.01 / 0.51 + 0.16 / 0.66 + 1.0) / 3
    assert map_fit(points, np.eye(4), tree, sigma, "cost") == pytest.approx(-cost)
    shifted = np.eye(4)
    shifted[0, 3] = -0.1  # the first two points 0.0 and 0.3 m off: a better fit
    assert map_fit(points, shifted, tree, sigma, "cost") > map_fit(points, np.eye(4), tree,
                                                                   sigma, "cost")
    # KISS-ICP's measure of a correction: |t| + 2 r sin(theta / 2)
    turn = from_6dof(np.array([0.3, 0.4, 0, 0, 0, np.radians(1.0)]))
    assert model_error(turn, 100.0) == pytest.approx(0.5 + 200 * np.sin(np.radians(0.5)))


#: KISS-ICP's settings of the two-guess tests: one thread, the pool's
ONE = dict(voxel_size=1.0, max_range=50.0, progress=False, threads=1)


@pytest.fixture(scope="module")
def uneven_start():
    """The first 6 scans of ``uneven_drive``, their poses and plain KISS-ICP's on them."""
    scans, gt = uneven_drive()
    return scans[:6], gt[:6], run_kiss_icp(scans[:6], **ONE)


def test_the_two_guess_run_is_plain_kiss_icp_where_the_learned_guess_is_wrong(uneven_start):
    from pco.evaluation.guesses import TwoGuess

    scans, gt, plain = uneven_start
    options = ONE
    wrong = relative_poses(gt).copy()
    wrong[:, 1, 3] += 8.0  # 8 m to the side: ICP from there ends in a wrong minimum
    stats = {}
    two = run_kiss_icp(scans, guesses=wrong, two_guess=TwoGuess(), stats=stats, **options)
    assert stats["tried"] == len(scans) - 1 and stats["kept"] == 0
    np.testing.assert_allclose(two, plain, atol=1e-9)  # the same registrations (TBB's sums)
    # with the true motions as the learned guess it is at least as good as either guess alone
    true = relative_poses(gt)
    two = run_kiss_icp(scans, guesses=true, two_guess=TwoGuess(), stats=stats, **options)
    guided = run_kiss_icp(scans, guesses=true, **options)
    assert _errors(gt, two).max() <= max(_errors(gt, plain).max(), _errors(gt, guided).max()) + 0.01


def test_plain_kiss_icp_beside_the_two_guess_run_shares_its_registrations(uneven_start):
    from pco.evaluation.guesses import TwoGuess

    scans, gt, plain = uneven_start
    options = ONE
    learned = relative_poses(gt)
    learned[3:, 0, 3] += 1.5  # right for the first three scans, then 1.5 m long
    # the cost tells registrations apart where the inlier count ties: it parts from the plain run
    alone, together = {}, {}
    two = run_kiss_icp(scans, guesses=learned, two_guess=TwoGuess("cost"), stats=alone,
                       **options)
    both = run_kiss_icp(scans, guesses=learned, two_guess=TwoGuess("cost"),
                        stats=together, beside=True, **options)
    # each is the run it would be alone (to the rounding of TBB's sums), and so are the scans
    # it kept DeepPCO's registration at
    np.testing.assert_allclose(both, two, atol=1e-9)
    np.testing.assert_allclose(together["plain"]["poses"], plain, atol=1e-9)
    assert (together["tried"], together["kept"]) == (alone["tried"], alone["kept"])
    assert alone["kept"] > 0  # it did part from the plain run
    assert together["plain"]["frames_per_s"] > 0 and together["frames_per_s"] > 0
    with pytest.raises(IcpError, match="two_guess: needs guesses"):
        run_kiss_icp(scans, two_guess=TwoGuess(), **options)
    with pytest.raises(IcpError, match="beside: plain KISS-ICP runs beside a two-guess run"):
        run_kiss_icp(scans, guesses=learned, beside=True, **options)
    with pytest.raises(IcpError, match="two_guess.fit 'fitness'"):
        TwoGuess(fit="fitness")
    with pytest.raises(IcpError, match="two_guess.margin -0.1"):
        TwoGuess(margin=-0.1)


def _children(pid: int) -> dict[int, str]:
    """The live processes whose parent is ``pid`` (from /proc): pid -> command line."""
    from pathlib import Path

    out = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
            if int(fields[1]) == pid and fields[0] != "Z":
                out[int(stat.parent.name)] = (stat.parent / "cmdline").read_bytes().decode(
                    errors="replace").replace("\0", " ")
        except (OSError, IndexError, ValueError):  # it ended while being read
            pass
    return out


def _alive(pid: int) -> bool:
    from pathlib import Path

    try:  # a zombie has ended: only its exit status is left for a parent to collect
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return False


@pytest.mark.skipif(not __import__("pathlib").Path("/proc/self/stat").is_file(),
                    reason="lists processes from /proc (Linux)")
def test_the_pool_workers_die_with_a_parent_killed_mid_study(street_drive, tmp_path):
    import os
    import signal
    import subprocess
    import sys
    import time

    scans, gt = street_drive
    write_sequence(tmp_path, scans, gt, np.eye(4))
    job = {"root": str(tmp_path), "sequence": "04", "voxel_size": 1.0, "max_range": 50.0}
    study = subprocess.Popen([sys.executable, "-c", (
        "from pco.evaluation.icp import run_kiss_icp_jobs\n"
        f"run_kiss_icp_jobs([{job!r}] * 40, workers=2)\n")])
    children = {}
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:  # its two workers and the resource tracker
            children = _children(study.pid)
            workers = [p for p, cmd in children.items() if "spawn_main" in cmd]
            if len(workers) == 2 and len(children) == 3:
                break
            assert study.poll() is None, "the study ended before it was killed"
            time.sleep(0.1)
        else:
            pytest.fail(f"no pool of two workers and a tracker under the study: {children}")
        time.sleep(1.0)  # the workers are past their start and into the jobs
        os.kill(study.pid, signal.SIGKILL)
        study.wait()
        deadline = time.monotonic() + 15
        while any(map(_alive, children)) and time.monotonic() < deadline:
            time.sleep(0.1)
        left = {p: cmd for p, cmd in children.items() if _alive(p)}
        assert not left, f"left behind by the killed study: {left}"
    finally:  # nothing of this test outlives it, whatever it found
        study.kill()
        for pid in filter(_alive, children):
            os.kill(pid, signal.SIGKILL)
