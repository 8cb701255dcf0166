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
    """Where KISS-ICP's poses of a test drive's first ``frames`` scans, uncorrupted and from
    its own guess, are kept (the evaluation's; the studies reuse them): ``.txt``, and beside
    it ``.json`` with the run's ``frames_per_s``."""
    return cfg.runs_dir / "kiss-icp" / f"{cfg.data_root.name}-{sequence}-{frames}.txt"


def icp_job(cfg, sequence: str, frames: int, **extra) -> dict:
    """A ``run_kiss_icp_jobs`` job: the first ``frames`` scans of a drive, at the profile's
    KISS-ICP settings; kept at ``poses_path`` unless ``extra`` corrupts or guides it."""
    job = {"root": str(cfg.data_root), "sequence": sequence, "frames": slice(0, frames),
           "voxel_size": cfg.eval.icp_voxel_size, "max_range": cfg.eval.icp_max_range, **extra}
    plain = job.get("corruption") is None and job.get("guesses") is None
    return {**job, "keep": poses_path(cfg, sequence, frames) if plain else None}


def _scans(job: dict):
    from pco.corruptions import CorruptedSequence

    scans = KittiOdometry(job["root"], job["sequence"], frames=job.get("frames"))
    if job.get("corruption") is not None:
        scans = CorruptedSequence(scans, job["corruption"], job.get("sensor"))
    return scans


def _icp_job(job: dict) -> tuple[np.ndarray, dict]:
    """Worker: read the job's scans (corrupted if asked) and run KISS-ICP on one core."""
    stats = {}
    poses = run_kiss_icp(_scans(job), voxel_size=job.get("voxel_size"),
                         max_range=job.get("max_range", 100.0), threads=1, progress=False,
                         stats=stats, guesses=job.get("guesses"))
    return poses, stats


def is_kept(path) -> bool:
    """Whether a ``keep`` file (``poses_path``) holds a run: its poses and its stats."""
    return path.is_file() and path.with_suffix(".json").is_file()


def _kept(job: dict) -> tuple[np.ndarray, dict] | None:
    """A job's poses and stats from its ``keep`` file, or from the kept run of more of the
    drive's first scans (``_longer_runs``), if that is newer than every scan."""
    import json

    from pco.data.kitti import read_poses

    path = job.get("keep")
    if path is None:
        return None
    newest = max(f.stat().st_mtime for f in KittiOdometry(job["root"], job["sequence"]).files)
    frames = job["frames"].stop
    for kept in [path, *_longer_runs(path)]:
        if is_kept(kept) and kept.stat().st_mtime >= newest:
            return (read_poses(kept)[:frames],
                    json.loads(kept.with_suffix(".json").read_text()))
    return None


def _longer_runs(path) -> list:
    """The kept runs (``poses_path``) of the same drive over more of its first scans, fewest
    first: KISS-ICP is causal, so the first n poses of a longer run over the same scans (one
    thread, the same settings) are exactly those of a run over the first n."""
    head, _, count = path.stem.rpartition("-")
    longer = {}
    for other in path.parent.glob(f"{head}-*.txt"):
        other_head, _, n = other.stem.rpartition("-")
        if other_head == head and n.isdigit() and int(n) > int(count):
            longer[int(n)] = other
    return [longer[n] for n in sorted(longer)]


def _keep(job: dict, poses: np.ndarray, stats: dict) -> None:
    import json
    import os

    from pco.data.kitti import write_poses

    path = job["keep"]
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.json.tmp")
    tmp.write_text(json.dumps({"frames_per_s": float(stats["frames_per_s"])}))
    os.replace(tmp, path.with_suffix(".json"))
    write_poses(path, poses)  # last: the poses' time is the pair's


def longest_first(jobs: list[dict]) -> list[int]:
    """The jobs' indices by their scan count, most first (ties in order): with two processes
    the last job to start is a short one, so neither core idles long at the end."""
    sizes = [len(KittiOdometry(j["root"], j["sequence"], frames=j.get("frames"))) for j in jobs]
    return sorted(range(len(jobs)), key=lambda i: -sizes[i])


def run_kiss_icp_jobs(jobs: list[dict], workers: int | None = None,
                      progress: bool = False) -> list[tuple[np.ndarray, dict]]:
    """Several KISS-ICP odometries at once, one process and one thread each (KISS-ICP gains
    little from a second thread here, a second process doubles the frames per second).

    A job: ``root``, ``sequence``, optional ``frames`` (a slice), ``corruption`` and
    ``sensor`` (``pco.corruptions``), ``guesses``, ``voxel_size``, ``max_range``, and
    ``keep``: a poses file (``poses_path``) that is read instead of running while newer than
    the scans, and written after. Returns (poses, stats) per job, in order;
    ``stats["frames_per_s"]`` is one process's. Longest first (``longest_first``).
    """
    import multiprocessing
    import os
    from concurrent.futures import ProcessPoolExecutor

    from tqdm.auto import tqdm

    out = [_kept(job) for job in jobs]
    todo = [i for i in longest_first(jobs) if out[i] is None]
    if not todo:
        return out
    workers = min(workers or os.cpu_count() or 1, len(todo))
    bar = tqdm(total=len(todo), desc="KISS-ICP runs", unit="run", disable=not progress)
    try:
        if workers <= 1:
            for i in todo:
                out[i] = _icp_job(jobs[i])
                bar.update()
        else:
            # not fork: a lock that one of the parent's threads (torch's, TBB's) holds at the
            # fork stays locked in the child forever
            ctx = multiprocessing.get_context("spawn")
            with ProcessPoolExecutor(workers, mp_context=ctx) as pool:
                futures = {i: pool.submit(_icp_job, jobs[i]) for i in todo}
                for f in futures.values():
                    f.add_done_callback(lambda _: bar.update())
                for i, f in futures.items():
                    out[i] = f.result()
    finally:
        bar.close()
    for i in todo:
        if jobs[i].get("keep") is not None:
            _keep(jobs[i], *out[i])
    return out
