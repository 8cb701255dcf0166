"""KISS-ICP on a KITTI-layout sequence: the conventional baseline in place of the paper's LOAM.

KISS-ICP (Vizzo et al., "KISS-ICP: In Defense of Point-to-Point ICP", RA-L 2023)
registers each scan to a local voxel map with a robust point-to-point ICP and a
constant-velocity initial guess. It estimates Velodyne-frame poses, the frame
every pose in pco lives in, so its trajectory goes straight into
``pco.evaluate`` beside the networks' integrated predictions; write it for KITTI
tools with ``pco.evaluate.write_kitti_trajectory(path, poses, seq.Tr)``.
"""

from __future__ import annotations

import time

import numpy as np

from pco.data.kitti import KittiOdometry
from pco.evaluate import KITTI_LENGTHS, evaluate_trajectory


class IcpError(ValueError):
    """A scan KISS-ICP cannot register (wrong shape, empty, NaN) or a bad setting."""


def _config(voxel_size, max_range, min_range, threads):
    from kiss_icp.config import KISSConfig

    if not max_range > min_range >= 0:
        raise IcpError(f"max_range {max_range} must exceed min_range {min_range} >= 0")
    if voxel_size is not None and not voxel_size > 0:
        raise IcpError(f"voxel_size {voxel_size}: must be a positive length (m)")
    cfg = KISSConfig()
    cfg.data.max_range, cfg.data.min_range = float(max_range), float(min_range)
    # our scans are motion-compensated or simulated without distortion; deskew needs per-point times
    cfg.data.deskew = False
    # KISS-ICP's own default (kiss_icp.config.load_config): 1 % of the range
    cfg.mapping.voxel_size = float(voxel_size) if voxel_size else float(max_range) / 100.0
    cfg.registration.max_num_threads = int(threads)
    return cfg


def guided_kiss_icp(config):
    """A ``KissICP`` whose next initial guess can come from outside (a learned prior).

    KISS-ICP guesses each scan's pose as ``last_pose @ last_delta``: the last motion
    again (constant velocity). ``register_frame(frame, times, motion)`` first sets
    ``last_delta`` to ``motion``, the relative pose from the last scan to this one that
    another odometry predicts (DeepPCO's, notebook 07), so the guess becomes
    ``last_pose @ motion``; KISS-ICP's own update then runs unchanged (its adaptive
    threshold learns from how far ICP moved from this guess). ``motion=None`` keeps
    the constant-velocity guess.
    """
    from kiss_icp.kiss_icp import KissICP

    class GuidedKissICP(KissICP):
        def register_frame(self, frame, timestamps, motion=None):
            if motion is not None:
                self.last_delta = np.asarray(motion, dtype=np.float64)
            return super().register_frame(frame, timestamps)

    return GuidedKissICP(config)


def run_kiss_icp(sequence, voxel_size: float | None = None, max_range: float = 100.0,
                 min_range: float = 0.0, min_z: float | None = None,
                 correct_kitti_scan: bool = False, threads: int = 0, progress: bool = True,
                 stats: dict | None = None, guesses: np.ndarray | None = None) -> np.ndarray:
    """Run KISS-ICP over a sequence; return (N, 4, 4) Velodyne-frame poses, the first = I.

    ``sequence`` is a ``KittiOdometry`` or any list of (M, 3+) scans. ``voxel_size``
    defaults to ``max_range / 100`` (KISS-ICP's own default). ``correct_kitti_scan``
    applies KISS-ICP's 0.22 deg vertical-angle fix of real KITTI HDL-64E scans (its
    KITTI loader does); simulated scans need none. ``min_z`` (m, sensor frame) drops the
    points below it, off by default: a perfectly flat simulated road returns the same
    rings around the sensor in every scan, and matching ring to ring pulls point-to-point
    ICP towards standing still (the road is ~1.73 m below the sensor, so ``min_z=-1.4``
    removes it). ``threads`` 0 uses every core.
    Pass a dict as ``stats`` to receive ``seconds`` and ``frames_per_s`` (ICP only,
    reading the scans excluded). ``guesses``: (N-1, 4, 4) relative poses, scan i-1 to
    scan i, used as the initial guess of scan i instead of constant velocity
    (``guided_kiss_icp``).
    """
    from kiss_icp.pybind import kiss_icp_pybind

    odometry = guided_kiss_icp(_config(voxel_size, max_range, min_range, threads))
    n = len(sequence)
    if guesses is not None:
        guesses = np.asarray(guesses, dtype=np.float64)
        if guesses.shape != (n - 1, 4, 4):
            raise IcpError(f"guesses: shape {guesses.shape}, expected ({n - 1}, 4, 4): one "
                           f"relative pose per pair of the {n} scans")
        if not np.isfinite(guesses).all():
            raise IcpError("guesses: hold NaN or inf")
        # KISS-ICP (Sophus) aborts the process on a rotation a few 1e-13 off orthogonal, as
        # poses read back from KITTI's text files are: take each one's nearest rotation
        u, _, vt = np.linalg.svd(guesses[:, :3, :3])
        u[np.linalg.det(u @ vt) < 0, :, -1] *= -1  # a rotation, not a reflection
        guesses = guesses.copy()
        guesses[:, :3, :3] = u @ vt
    poses = np.empty((n, 4, 4))
    name = getattr(sequence, "sequence", "scans")
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=n, desc=f"KISS-ICP {name}", unit="scan")
    no_times = np.array([])  # per-point times are only read when deskewing
    busy = 0.0
    for i in range(n):
        points = np.asarray(sequence[i])
        if points.ndim != 2 or points.shape[1] < 3 or len(points) == 0:
            raise IcpError(f"{name} scan {i}: expected (M, 3+) points, got shape {points.shape}")
        xyz = np.ascontiguousarray(points[:, :3], dtype=np.float64)
        if not np.isfinite(xyz).all():
            raise IcpError(f"{name} scan {i}: holds NaN or inf")
        if min_z is not None:
            xyz = xyz[xyz[:, 2] >= min_z]
            if len(xyz) == 0:
                raise IcpError(f"{name} scan {i}: no point left above min_z {min_z} m")
        start = time.perf_counter()
        if correct_kitti_scan:
            xyz = np.asarray(
                kiss_icp_pybind._correct_kitti_scan(kiss_icp_pybind._Vector3dVector(xyz)))
        motion = guesses[i - 1] if guesses is not None and i > 0 else None
        odometry.register_frame(xyz, no_times, motion)
        busy += time.perf_counter() - start
        poses[i] = odometry.last_pose
        if bar is not None:
            bar.update()
    if bar is not None:
        bar.close()
    if stats is not None:
        stats.update(seconds=busy, frames_per_s=n / busy if busy > 0 else float("inf"))
    return poses


def evaluate_icp(sequence: KittiOdometry, poses: np.ndarray | None = None,
                 lengths=KITTI_LENGTHS, **icp_options) -> dict:
    """KISS-ICP's metrics on one sequence, the same as a network's (``evaluate_trajectory``).

    Runs ``run_kiss_icp(sequence, **icp_options)`` unless ``poses`` are given. The
    trajectory is started at the ground truth's first pose; the KITTI metric is
    computed in the camera frame (``sequence.Tr``), as the benchmark does. Returns
    the metrics plus ``poses`` (Velodyne frame) and ``frames_per_s`` (NaN if not run here).
    """
    if sequence.poses is None:
        raise IcpError(f"sequence {sequence.sequence}: no ground-truth poses to evaluate against")
    stats = {"frames_per_s": float("nan")}
    if poses is None:
        poses = run_kiss_icp(sequence, stats=stats, **icp_options)
    poses = np.asarray(poses, dtype=np.float64)
    if poses.shape != sequence.poses.shape:
        raise IcpError(f"poses: shape {poses.shape} does not match the ground truth's "
                       f"{sequence.poses.shape} of sequence {sequence.sequence}")
    est = sequence.poses[0] @ poses  # KISS-ICP starts at I; the ground truth need not
    out = evaluate_trajectory(sequence.poses, est, Tr=sequence.Tr, lengths=lengths)
    out.update(poses=est, frames_per_s=stats["frames_per_s"])
    return out


def poses_path(cfg, sequence: str, frames: int):
    """Where the evaluation keeps KISS-ICP's poses of a whole test drive (``frames`` scans)."""
    return cfg.runs_dir / "kiss-icp" / f"{cfg.data_root.name}-{sequence}-{frames}.txt"


def _icp_job(job: dict) -> tuple[np.ndarray, dict]:
    """Worker: read the job's scans (corrupted if asked) and run KISS-ICP on one core."""
    from pco.corruptions import CorruptedSequence

    scans = KittiOdometry(job["root"], job["sequence"], frames=job.get("frames"))
    if job.get("corruption") is not None:
        scans = CorruptedSequence(scans, job["corruption"], job.get("sensor"))
    stats = {}
    poses = run_kiss_icp(scans, voxel_size=job.get("voxel_size"),
                         max_range=job.get("max_range", 100.0), threads=1, progress=False,
                         stats=stats, guesses=job.get("guesses"))
    return poses, stats


def run_kiss_icp_jobs(jobs: list[dict], workers: int | None = None,
                      progress: bool = False) -> list[tuple[np.ndarray, dict]]:
    """Several KISS-ICP odometries at once, one process and one thread each (KISS-ICP gains
    little from a second thread here, a second process doubles the frames per second).

    A job: ``root``, ``sequence``, optional ``frames`` (a slice), ``corruption`` and
    ``sensor`` (``pco.corruptions``), ``guesses``, ``voxel_size``, ``max_range``. Returns
    (poses, stats) per job, in order; ``stats["frames_per_s"]`` is one process's.
    """
    import multiprocessing
    import os
    from concurrent.futures import ProcessPoolExecutor

    from tqdm.auto import tqdm

    if not jobs:
        return []
    workers = min(workers or os.cpu_count() or 1, len(jobs))
    bar = tqdm(total=len(jobs), desc="KISS-ICP runs", unit="run", disable=not progress)
    try:
        if workers <= 1:
            out = []
            for job in jobs:
                out.append(_icp_job(job))
                bar.update()
            return out
        ctx = multiprocessing.get_context("fork" if "fork" in
                                          multiprocessing.get_all_start_methods() else "spawn")
        with ProcessPoolExecutor(workers, mp_context=ctx) as pool:
            futures = [pool.submit(_icp_job, job) for job in jobs]
            for f in futures:
                f.add_done_callback(lambda _: bar.update())
            return [f.result() for f in futures]
    finally:
        bar.close()
