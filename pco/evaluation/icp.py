"""KISS-ICP on a KITTI-layout sequence: the conventional baseline in place of the paper's LOAM.

KISS-ICP (Vizzo et al., "KISS-ICP: In Defense of Point-to-Point ICP", RA-L 2023)
registers each scan to a local voxel map with a robust point-to-point ICP and a
constant-velocity initial guess. It estimates Velodyne-frame poses, the frame
every pose in pco lives in, so its trajectory goes straight into
``pco.evaluation.metrics`` beside the networks' integrated predictions; write it for KITTI
tools with ``pco.evaluation.metrics.write_kitti_trajectory(path, poses, seq.Tr)``.
"""

from __future__ import annotations

import time

import numpy as np

from pco.data.kitti import KittiOdometry
from pco.evaluation.guesses import IcpError, TwoGuess, guided_kiss_icp, two_guess_kiss_icp
from pco.evaluation.metrics import KITTI_LENGTHS, evaluate_trajectory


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


def run_kiss_icp(sequence, voxel_size: float | None = None, max_range: float = 100.0,
                 min_range: float = 0.0, min_z: float | None = None,
                 correct_kitti_scan: bool = False, threads: int = 0, progress: bool = True,
                 stats: dict | None = None, guesses: np.ndarray | None = None,
                 two_guess: TwoGuess | None = None, beside: bool = False) -> np.ndarray:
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
    (``guided_kiss_icp``), or beside it with ``two_guess`` (``two_guess_kiss_icp``; stats
    gain ``tried`` and ``kept``, its scans registered from both guesses and those that
    kept the learned one, and ``fits``, constant velocity's fit per scored scan and whether the
    learned registration was kept there). ``beside`` (with ``two_guess``): plain KISS-ICP runs in the same
    pass over the scans and lends the two-guess run its registration until that one first
    keeps a learned registration (their states are equal up to there); its poses and
    speed come back as ``stats["plain"]``.
    """
    config = _config(voxel_size, max_range, min_range, threads)
    n = len(sequence)
    guesses = _checked_guesses(guesses, n)
    if two_guess is not None and guesses is None:
        raise IcpError("two_guess: needs guesses, the learned guess of each scan")
    if beside and two_guess is None:
        raise IcpError("beside: plain KISS-ICP runs beside a two-guess run only (two_guess)")
    odometry = (guided_kiss_icp(config) if two_guess is None
                else two_guess_kiss_icp(config, two_guess))
    plain = two_guess_kiss_icp(config, two_guess) if beside else None
    poses, plain_poses = np.empty((n, 4, 4)), np.empty((n, 4, 4))
    name = getattr(sequence, "sequence", "scans")
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=n, desc=f"KISS-ICP {name}", unit="scan")
    no_times = np.array([])  # per-point times are only read when deskewing
    # seconds: shared (scan fix, voxelizing), own, plain's, and plain's lent to the two-guess run
    clock = dict.fromkeys(("shared", "own", "plain", "lent"), 0.0)
    for i in range(n):
        xyz = _scan_points(sequence, i, name, min_z)
        start = time.perf_counter()
        if correct_kitti_scan:
            from kiss_icp.pybind import kiss_icp_pybind

            xyz = np.asarray(
                kiss_icp_pybind._correct_kitti_scan(kiss_icp_pybind._Vector3dVector(xyz)))
        motion = guesses[i - 1] if guesses is not None and i > 0 else None
        if two_guess is None:
            odometry.register_frame(xyz, no_times, motion)
            clock["own"] += time.perf_counter() - start
        else:
            # the same for both odometries: no deskewing (_config), so no state enters it
            frame = odometry.preprocessor.preprocess(xyz, no_times, odometry.last_delta)
            source, frame_downsample = odometry.voxelize(frame)
            own, mark = None, time.perf_counter()
            clock["shared"] += mark - start
            if plain is not None:
                plain_poses[i] = plain.register(source, frame_downsample)
                took = time.perf_counter() - mark
                clock["plain"] += took
                if odometry.kept == 0:  # the same state so far: the same registration
                    own, clock["lent"] = plain_poses[i], clock["lent"] + took
                mark += took
            odometry.register(source, frame_downsample, motion, own)
            clock["own"] += time.perf_counter() - mark
        poses[i] = odometry.last_pose
        if bar is not None:
            bar.update()
    if bar is not None:
        bar.close()
    if stats is not None:
        stats.update(_speed(n, clock["shared"] + clock["own"] + clock["lent"]))
        if two_guess is not None:
            stats.update(tried=odometry.tried, kept=odometry.kept, fits=odometry.fits)
        if plain is not None:
            stats["plain"] = {"poses": plain_poses, **_speed(n, clock["shared"] + clock["plain"])}
    return poses


def _speed(frames: int, seconds: float) -> dict:
    return {"seconds": seconds, "frames_per_s": frames / seconds if seconds > 0 else float("inf")}


def _checked_guesses(guesses, n: int) -> np.ndarray | None:
    """``guesses`` as (n-1, 4, 4) float64 relative poses with exact rotations."""
    if guesses is None:
        return None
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
    return guesses


def _scan_points(sequence, i: int, name: str, min_z: float | None) -> np.ndarray:
    """Scan ``i``'s (M, 3) float64 points, checked, those below ``min_z`` dropped."""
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
    return xyz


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
    from pco.data.corruptions import CorruptedSequence

    scans = KittiOdometry(job["root"], job["sequence"], frames=job.get("frames"))
    if job.get("corruption") is not None:
        scans = CorruptedSequence(scans, job["corruption"], job.get("sensor"))
    return scans


def _icp_job(job: dict) -> tuple[np.ndarray, dict]:
    """Worker: read the job's scans (corrupted if asked) and run KISS-ICP on one core."""
    stats = {}
    poses = run_kiss_icp(_scans(job), voxel_size=job.get("voxel_size"),
                         max_range=job.get("max_range", 100.0), threads=1, progress=False,
                         stats=stats, guesses=job.get("guesses"),
                         two_guess=job.get("two_guess"), beside=job.get("beside", False))
    return poses, stats


def is_kept(path) -> bool:
    """Whether a ``keep`` file (``poses_path``) holds a run: its poses and its stats."""
    return path.is_file() and path.with_suffix(".json").is_file()


def kept_run(job: dict) -> tuple[np.ndarray, dict] | None:
    """A job's poses and stats from its ``keep`` file, or from the kept run of more of the
    drive's first scans (``_longer_runs``), if that is newer than every scan. A two-guess
    job is never read back: its ``keep`` is where its ``beside`` plain run is kept."""
    import json

    from pco.data.kitti import read_poses

    path = job.get("keep")
    if path is None or job.get("two_guess") is not None:
        return None
    runs = [kept for kept in [path, *_longer_runs(path)] if is_kept(kept)]
    if not runs:  # nothing kept: the scans need not be listed
        return None
    newest = max(f.stat().st_mtime for f in KittiOdometry(job["root"], job["sequence"]).files)
    frames = job["frames"].stop
    for kept in runs:
        if kept.stat().st_mtime >= newest:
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

    if job.get("two_guess") is not None:  # the plain run beside it is what is kept
        if not job.get("beside"):
            return
        poses, stats = stats["plain"]["poses"], stats["plain"]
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


def die_with_parent(parent: int) -> None:
    """Pool initializer: the worker exits when ``parent``, the process that started it, dies
    (killed with -9 it would leave its workers, ~100 MB each, and the resource tracker idle
    for good): at once on Linux (prctl's PR_SET_PDEATHSIG), within a second elsewhere on
    POSIX (a thread watching for the worker to be handed to another parent)."""
    import os
    import signal
    import sys
    import threading

    if sys.platform.startswith("linux"):
        import ctypes

        PR_SET_PDEATHSIG = 1  # <linux/prctl.h>
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL))
    if os.getppid() != parent:  # it died before the signal was asked for
        os._exit(1)

    def watch():
        while os.getppid() == parent:
            time.sleep(1.0)
        os._exit(1)

    threading.Thread(target=watch, name="die-with-parent", daemon=True).start()


def run_kiss_icp_jobs(jobs: list[dict], workers: int | None = None,
                      progress: bool = False) -> list[tuple[np.ndarray, dict]]:
    """Several KISS-ICP odometries at once, one process and one thread each (KISS-ICP gains
    little from a second thread here, a second process doubles the frames per second).

    A job: ``root``, ``sequence``, optional ``frames`` (a slice), ``corruption`` and
    ``sensor`` (``pco.data.corruptions``), ``guesses``, ``two_guess`` and ``beside``
    (``run_kiss_icp``), ``voxel_size``, ``max_range``, and ``keep``: a poses file
    (``poses_path``) that is read instead of running while newer than the scans, and written
    after (a two-guess job's: its plain run beside it, never read instead). Returns
    (poses, stats) per job, in order; ``stats["frames_per_s"]`` is one process's. Longest
    first (``longest_first``).
    """
    import multiprocessing
    import os
    from concurrent.futures import ProcessPoolExecutor

    from tqdm.auto import tqdm

    out = [kept_run(job) for job in jobs]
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
            with ProcessPoolExecutor(workers, mp_context=ctx, initializer=die_with_parent,
                                     initargs=(os.getpid(),)) as pool:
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
