"""Synthetic KITTI: a simulated HDL-64E drive through procedural streets, in KITTI's layout.

The embedded default dataset of the suite: everything downstream reads it with
``KittiOdometry`` exactly as it reads real KITTI odometry (Geiger et al. 2012),
so what a lesson shows on it carries over. One call writes::

    ROOT/sequences/XX/velodyne/NNNNNN.bin   (N, 4) float32 x, y, z, reflectance
    ROOT/sequences/XX/calib.txt             P0..P3 and Tr (Velodyne -> camera 0)
    ROOT/sequences/XX/times.txt             10 Hz
    ROOT/poses/XX.txt                       camera-0 poses (KITTI's ground-truth format)
    ROOT/sequences/XX/.pco-synthetic.json   the generation parameters (the "done" mark)

Each sequence id has a character like KITTI's drive of that number (01 a fast
highway, 04 a nearly straight road at ~1.46 m/frame into open land, 10 a curvy
drive at ~0.8 m/frame, ...), and the training sequences together cover every
speed and turn rate of the test sequences 04 and 10 (Section V-A's split).
The same (sequence, seed, parameters) always gives byte-identical files; a
sequence whose manifest matches is skipped, an interrupted one is resumed.

    simulate("data/synthetic-quick", sequences=["00", "04"], frames=200)
    python -m pco simulate --root DIR --sequences 00-10 --frames 200 --poses kitti/poses
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import os
import selectors
import subprocess
import sys
import tempfile
import warnings
from pathlib import Path

import numpy as np

try:
    import fcntl  # POSIX: one writer per sequence across processes (tests, notebooks, CLI)
except ImportError:  # Windows: no lock; do not generate one root from two processes at once
    fcntl = None
from scipy.spatial.transform import Rotation

from pco.config.data import SensorConfig
from pco.config.progress import show_progress
from pco.data import styles
from pco.data.kitti import (PRUNED, camera_to_velodyne, read_poses, velodyne_to_camera,
                            write_calib, write_poses, write_scan)
from pco.data.lidar import DriveStyle, Lidar, procedural_drive
from pco.data.scene import Road, Street, build_world, road_under
from pco.data.seeds import sequence_key
from pco.geometry import inverse, relative_poses, rotation_angle

VERSION = 5  # bump when the generator changes what it writes: stale datasets regenerate
MANIFEST = ".pco-synthetic.json"  # written last: the sequence is complete
PARTIAL = ".pco-synthetic.partial.json"  # the parameters of a run in progress (to resume)
LOCK = ".pco-synthetic.lock"

HIGHWAY = Road(right=-5.0, left=16.0, curb=0.02, rails=(-5.6, 7.05), parking=(),
               markings=((-1.85, False), (1.875, True), (5.625, False), (8.5, False),
                         (12.25, True), (15.85, False)),
               lanes=((3.75, 1), (10.4, -1), (14.1, -1)))
#: one drive style and street per KITTI sequence id: speeds (m/frame) after KITTI's table
DRIVES = {
    "00": (DriveStyle((0.55, 1.3), corners=6, bends=4), Street()),
    "01": (DriveStyle((1.8, 2.7), corners=0, bends=4, bend_radius=(150, 600)),
           Street(road=HIGHWAY, buildings=0.15, setback=(10, 40), parked=0, traffic=12,
                  traffic_speed=(18, 30), trees=0.3)),
    "02": (DriveStyle((0.8, 1.6), corners=3, bends=4), Street(setback=(1, 10), height=(4, 15))),
    "03": (DriveStyle((0.5, 1.0), corners=3, bends=8),
           Street(open_parts=2, buildings=0.6, setback=(2, 12), height=(4, 10), trees=0.7)),
    "04": (DriveStyle((1.42, 1.52), corners=0, bends=4, bend_radius=(400, 1500), hills=0.02),
           Street(open_from=0.5, open_parts=0, parked=0.3)),
    "05": (DriveStyle((0.5, 1.2), corners=5, bends=4), Street()),
    "06": (DriveStyle((0.9, 1.6), corners=4, bends=2), Street(setback=(1, 8))),
    "07": (DriveStyle((0.4, 1.1), corners=6, bends=3), Street(parked=0.7)),
    "08": (DriveStyle((0.5, 1.3), corners=5, bends=4), Street()),
    "09": (DriveStyle((0.9, 1.7), corners=3, bends=6), Street(buildings=0.7, setback=(1, 10))),
    "10": (DriveStyle((0.55, 1.1), corners=8, bends=10, bend_radius=(40, 200)),
           Street(buildings=0.75)),
}


#: drives where a constant-velocity guess is wrong (notebook 07), each a change of the
#: sequence's own drive style and street: (DriveStyle fields, Street fields)
SCENARIOS = {
    # stop and go: a new cruise speed every 1.5-3 s, braking at 6 m/s^2 (an emergency stop
    # is ~8), pulling away at 3 m/s^2
    "braking": ({"speed": (0.1, 1.6), "hold": (1.5, 3.0), "brake": 6.0, "accel": 3.0}, {}),
    # sharp turns at speed: 10 corners per km of radius 12-25 m taken at up to 7 m/s^2
    "turns": ({"speed": (1.0, 1.5), "corners": 10, "corner_radius": (12.0, 25.0),
               "lateral": 7.0}, {}),
    # after the first 30 % an empty road between guard rails: no building, tree, pole or
    # car to hold a registration along the road
    "featureless": ({}, {"open_from": 0.3, "open_parts": 0, "bare_open": True,
                         "road": HIGHWAY, "parked": 0.0, "traffic": 0.0}),
}


class SyntheticError(ValueError):
    """A bad simulator setting or a root the simulator must not write into."""


def simulate(root, sequences=("00",), frames: int = 200, sensor: SensorConfig | None = None,
             seed: int = 0, poses_file=None, progress: bool | None = None,
             workers: int | None = None, scenario: str | None = None, skip: int = 1,
             speeds=None) -> Path:
    """Write synthetic KITTI sequences under ``root`` (skipping complete ones); returns root.

    ``poses_file``: a KITTI poses file (camera-0 frame) to drive along instead of the
    procedural drive, or a folder holding ``XX.txt`` per sequence (e.g. KITTI's
    ``poses/``); a file with fewer poses than ``frames`` shortens that sequence (warned).
    ``scenario``: one of ``SCENARIOS`` (braking, turns, featureless) changes each
    sequence's drive. ``skip``: keep every ``skip``-th scan of the drive (dropped
    frames: scan j of a skip-k drive is scan j*k of the same drive at skip 1, so the
    motion per frame is k times larger). ``speeds``: (low, high) m/frame, every sequence's
    cruise speeds drawn from this band instead of its style's (``styles.widened``).
    Sequences run in parallel on ``workers`` processes (default: 2, or the cores there are).
    ``progress``: one bar over every scan; by default on a terminal or in Jupyter
    (``pco.config.progress``).
    """
    root, sensor = Path(root), sensor or SensorConfig()
    _check(sensor, frames, [scenario] if scenario is not None else [])
    if not (isinstance(skip, (int, np.integer)) and skip >= 1):
        raise SyntheticError(f"simulate: skip={skip!r}: need an integer >= 1")
    if skip > 1 and poses_file is not None:
        raise SyntheticError("simulate: skip applies to the procedural drive, not to --poses")
    if speeds is not None and not (len(speeds) == 2 and 0 < speeds[0] < speeds[1]):
        raise SyntheticError(f"simulate: speeds={speeds!r}: need (low, high), 0 < low < high")
    _generate_missing([_job(root, sequence_id(s), frames, sensor, seed, poses_file, scenario, skip,
                            speeds) for s in sequences], progress, workers)
    return root


def simulate_scenarios(roots: dict, sequence="10", frames: int = 200,
                       sensor: SensorConfig | None = None, seed: int = 0,
                       progress: bool | None = None, workers: int | None = None) -> None:
    """``simulate(root, [sequence], scenario=name, ...)`` for each ``name: root`` of
    ``roots``, as one batch: the scenario drives are generated side by side on ``workers``
    processes (default: 2), as ``simulate`` runs several sequences, not one after another."""
    sensor = sensor or SensorConfig()
    _check(sensor, frames, list(roots))
    _generate_missing([_job(Path(root), sequence_id(sequence), frames, sensor, seed, None, name)
                       for name, root in roots.items()], progress, workers)


def _generate_missing(jobs: list[dict], progress, workers: int | None) -> None:
    """Generate the jobs' sequences that are not complete under their roots yet."""
    todo = [job for job in jobs if not _complete(Path(job["root"]), job)]
    if todo:
        _run(todo, show_progress(progress), min(workers or 2, os.cpu_count() or 1, len(todo)))


def sequence_id(sequence) -> str:
    """'4' or 4 -> '04'; other names (letters, digits, '_', '-') as they are."""
    text = str(sequence)
    if not text or not all(c.isalnum() or c in "_-" for c in text):
        raise SyntheticError(f"sequence {text!r}: expected a name like 04 (letters, digits, _ -)")
    return f"{int(text):02d}" if text.isdigit() else text


def _check(sensor: SensorConfig, frames: int, scenarios=()) -> None:
    """One clear message for a setting the simulator cannot use."""
    unknown = [name for name in scenarios if name not in SCENARIOS]
    if unknown:
        raise SyntheticError(f"scenario '{unknown[0]}': unknown (known: {', '.join(SCENARIOS)})")
    checks = [
        (isinstance(frames, (int, np.integer)) and frames >= 2, f"frames={frames!r}: need >= 2"),
        (sensor.beams >= 1, f"sensor.beams={sensor.beams}: need >= 1"),
        (sensor.fov_up > sensor.fov_down, "sensor.fov_up must be above sensor.fov_down"),
        (-90 < sensor.fov_down and sensor.fov_up < 90, "sensor.fov_up/fov_down: within +-90 deg"),
        (sensor.azimuth_steps >= 8, f"sensor.azimuth_steps={sensor.azimuth_steps}: need >= 8"),
        (sensor.max_range > 0, f"sensor.max_range={sensor.max_range}: must be positive"),
        (sensor.range_noise >= 0, f"sensor.range_noise={sensor.range_noise}: must be >= 0"),
        (0 <= sensor.dropout < 1, f"sensor.dropout={sensor.dropout}: must be in [0, 1)"),
        (sensor.rate_hz > 0, f"sensor.rate_hz={sensor.rate_hz}: must be positive"),
    ]
    for ok, message in checks:
        if not ok:
            raise SyntheticError(f"simulate: {message}")


def _job(root: Path, sequence: str, frames: int, sensor, seed: int, poses_file,
         scenario: str | None = None, skip: int = 1, speeds=None) -> dict:
    """Everything one sequence's generation depends on (its manifest's ``params``)."""
    poses = None
    if poses_file is not None:
        path = Path(poses_file)
        path = path / f"{sequence}.txt" if path.is_dir() else path
        if not path.is_file():
            folder = path.parent
            there = sorted(p.name for p in folder.glob("*.txt")) if folder.is_dir() else []
            raise SyntheticError(f"poses for sequence {sequence}: no file {path}"
                                 + (f" (there: {', '.join(there)})" if there else ""))
        count = len(read_poses(path))
        if count < frames:
            warnings.warn(f"poses {path} holds {count} poses: sequence {sequence} gets {count} "
                          f"frames, not {frames}", stacklevel=3)
            frames = count
        poses = {"file": str(path.resolve()),
                 "sha256": hashlib.sha256(path.read_bytes()).hexdigest()}
    job = {"version": VERSION, "sequence": sequence, "frames": int(frames), "seed": int(seed),
           "sensor": dataclasses.asdict(sensor), "poses": poses, "root": str(root)}
    if scenario is not None:  # only when set: the plain drives keep their manifests
        job["scenario"] = scenario
    if skip > 1:
        job["skip"] = int(skip)
    if speeds is not None:
        job["speeds"] = [float(v) for v in speeds]
    if styles.is_drawn(sequence) and poses is None:  # a new distribution redraws these drives
        job["styles"] = styles.VERSION
    return job


def _params(job: dict) -> dict:
    """The parameters a manifest must match (the poses file by content, not by path)."""
    params = {k: v for k, v in job.items() if k != "root"}
    if params["poses"]:
        params["poses"] = params["poses"]["sha256"]
    return json.loads(json.dumps(params))


def _read_json(path: Path) -> dict:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return {}  # unreadable or half-written: the sequence counts as not done


def _complete(root: Path, job: dict) -> bool:
    """Done when its manifest (written last) matches and its files (or ``PRUNED``) are there."""
    folder = root / "sequences" / job["sequence"]
    if _read_json(folder / MANIFEST).get("params") != _params(job):
        return False
    names = {f.name for f in (folder / "velodyne").glob("*.bin")}
    pruned = _read_json(folder / "velodyne" / PRUNED).get("scans") == job["frames"]
    return ((pruned or names == {f"{i:06d}.bin" for i in range(job["frames"])})
            and (root / "poses" / f"{job['sequence']}.txt").is_file()
            and (folder / "calib.txt").is_file() and (folder / "times.txt").is_file())


def _run(todo: list[dict], progress: bool, workers: int) -> None:
    """Generate sequences, several at once in worker processes, with one progress bar.

    Workers are fresh interpreters (``python -m pco.data.synthetic``, the job on stdin,
    one byte on stdout per scan): unlike a multiprocessing pool this needs no
    ``if __name__ == "__main__"`` guard in the caller's script and is safe after torch.
    """
    from tqdm.auto import tqdm

    with tqdm(total=sum(j["frames"] for j in todo), disable=not progress, unit="scan",
              desc=f"simulating {len(todo)} sequence(s)") as bar:
        if workers <= 1 or os.name != "posix":  # selectors cannot wait on pipes on Windows
            for job in todo:
                _generate(job, report=bar.update)
            return
        waiting, running = list(todo), {}
        # the workers import this very pco (also when it is not installed) and keep BLAS to
        # one thread: the cores are already busy with one worker each
        package = str(Path(__file__).resolve().parents[2])
        env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1",
               "PYTHONPATH": os.pathsep.join(filter(None, [package, os.environ.get("PYTHONPATH")]))}
        with selectors.DefaultSelector() as events:
            try:
                while waiting or running:
                    while waiting and len(running) < workers:
                        job, log = waiting.pop(0), tempfile.TemporaryFile()
                        worker = subprocess.Popen([sys.executable, "-m", "pco.data.synthetic"],
                                                  stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                                  stderr=log, env=env)
                        worker.stdin.write(json.dumps(job).encode())
                        worker.stdin.close()
                        running[worker] = (job, log)
                        events.register(worker.stdout, selectors.EVENT_READ, worker)
                    for key, _ in events.select(timeout=1.0):
                        ticks = os.read(key.fileobj.fileno(), 4096)
                        bar.update(len(ticks))
                        if not ticks:  # the worker is done
                            events.unregister(key.fileobj)
                            _finish(key.data, *running.pop(key.data))
            finally:
                for worker in running:  # an error elsewhere or Ctrl-C: stop the others
                    worker.kill()
                    worker.wait()


def _finish(worker: subprocess.Popen, job: dict, log) -> None:
    """Reap a worker; a failure is raised here with the worker's own error message."""
    worker.stdout.close()
    if worker.wait() != 0:
        log.seek(0)
        lines = log.read().decode(errors="replace").strip().splitlines()
        raise SyntheticError(f"sequence {job['sequence']}: generation failed: "
                             + (lines[-1] if lines else f"exit status {worker.returncode}")
                             + ("\n" + "\n".join(lines[-15:]) if len(lines) > 1 else ""))
    log.close()


def _worker() -> None:
    """Entry of a worker process: generate the job read from stdin, tick per scan."""
    job = json.loads(sys.stdin.read())
    out = sys.stdout.buffer
    _generate(job, report=lambda n: (out.write(b"." * n), out.flush()))


@contextlib.contextmanager
def _locked(folder: Path):
    """Hold the sequence's lock file: another process generating it waits, then finds it done."""
    folder.mkdir(parents=True, exist_ok=True)
    with open(folder / LOCK, "w") as handle:
        if fcntl is not None:
            fcntl.flock(handle, fcntl.LOCK_EX)
        yield


def _generate(job: dict, report) -> None:
    """Generate one sequence unless another process just did (under the sequence's lock)."""
    with _locked(Path(job["root"]) / "sequences" / job["sequence"]):
        if _complete(Path(job["root"]), job):
            report(job["frames"])
        else:
            _write_sequence(job, report)


def _write_sequence(job: dict, report) -> None:
    """Write one sequence: scans first (resuming a matching interrupted run), then calib,
    times, poses and, last, the manifest that marks it complete."""
    root, sequence, frames = Path(job["root"]), job["sequence"], job["frames"]
    folder, params = root / "sequences" / sequence, _params(job)
    velodyne, manifest, partial = folder / "velodyne", folder / MANIFEST, folder / PARTIAL
    poses_out = root / "poses" / f"{sequence}.txt"
    scans = sorted(velodyne.glob("*.bin")) if velodyne.is_dir() else []
    marks = [_read_json(p).get("params") for p in (manifest, partial) if p.exists()]
    if scans and not marks:
        raise SyntheticError(f"{folder}: holds {len(scans)} scans not written by the simulator "
                             f"(no {MANIFEST}); refusing to overwrite them, choose another root")
    resume = params in marks
    velodyne.mkdir(parents=True, exist_ok=True)
    _write_text(partial, json.dumps({"params": params}, indent=1))
    for stale in [manifest, poses_out, velodyne / PRUNED, *velodyne.glob(".*.tmp*")]:
        stale.unlink(missing_ok=True)
    for scan in scans:  # other parameters, or past the requested count: not ours to keep
        if not resume or not scan.stem.isdigit() or int(scan.stem) >= frames:
            scan.unlink()

    sensor, seed = SensorConfig(**job["sensor"]), job["seed"]
    key = sequence_key(sequence)
    calib = make_calib(seed)
    style, street = drive_of(sequence, job.get("scenario"))
    if job.get("speeds"):
        style = styles.widened(style, job["speeds"])
    skip = job.get("skip", 1)
    if job["poses"]:
        poses = camera_to_velodyne(read_poses(job["poses"]["file"])[:frames], calib["Tr"])
        road = road_under(poses)
    else:  # the whole drive at the sensor's rate; a skip keeps every skip-th scan of it
        poses, road = procedural_drive(style, (frames - 1) * skip + 1,
                                       np.random.default_rng([seed, key, 2]), sensor.rate_hz)
    world, traffic, _ = build_world(road, street, np.random.default_rng([seed, key, 1]))
    lidar, points = Lidar(sensor, world), []
    for i in range(frames):
        path, at = velodyne / f"{i:06d}.bin", i * skip
        if not path.exists():  # a resumed run redoes only missing scans (each is seeded alone)
            scan = lidar.scan(poses, at, np.random.default_rng([seed, key, 3, at]),
                              traffic.at(at / sensor.rate_hz))
            write_scan(path, scan)
        points.append(path.stat().st_size // 16)
        report(1)

    poses = poses[::skip]
    write_calib(folder / "calib.txt", calib)
    _write_text(folder / "times.txt",
                "".join(f"{i * skip / sensor.rate_hz:.6e}\n" for i in range(frames)))
    relative = inverse(poses[0]) @ poses  # KITTI's ground truth starts at the identity
    write_poses(poses_out, velodyne_to_camera(relative, calib["Tr"]))
    _write_text(manifest, json.dumps({"params": params, "poses_file": job["poses"],
                                      "stats": drive_stats(relative, points)}, indent=1))
    partial.unlink(missing_ok=True)


def drive_of(sequence: str, scenario: str | None = None) -> tuple[DriveStyle, Street]:
    """The drive style and street of a sequence id (its KITTI namesake's, ``id % 11``; from
    ``styles.FIRST_DRAWN`` on a style drawn at random, ``pco.data.styles``), changed by a
    scenario of ``SCENARIOS``; other names drive like 00."""
    style, street = (styles.draw(sequence, HIGHWAY) if styles.is_drawn(sequence)
                     else DRIVES[f"{int(sequence) % 11:02d}" if sequence.isdigit() else "00"])
    if scenario is None:
        return style, street
    drive, lined = SCENARIOS[scenario]
    return dataclasses.replace(style, **drive), dataclasses.replace(street, **lined)


def make_calib(seed: int) -> dict[str, np.ndarray]:
    """A KITTI-like calibration: cameras P0..P3 (a stereo rig, 0.54 m baseline, colour
    cameras 6 cm beside the grey ones) and Tr, Velodyne -> camera 0.

    Tr turns the Velodyne axes into camera axes (x_cam = -y_velo, y_cam = -z_velo,
    z_cam = x_velo) with a small seeded mounting error (~0.3 deg) and the camera
    ~0.27 m ahead of and 0.08 m below the laser, as on KITTI's car.
    """
    rng = np.random.default_rng([seed, 4])
    axes = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
    mounting = Rotation.from_euler("xyz", rng.normal(0.0, 0.3, 3), degrees=True).as_matrix()
    Tr = np.eye(4)
    Tr[:3, :3] = mounting @ axes
    Tr[:3, 3] = np.array([-0.004, -0.076, -0.27]) + rng.normal(0.0, 0.003, 3)
    K = np.array([[710.0, 0.0, 610.0], [0.0, 710.0, 185.0], [0.0, 0.0, 1.0]])
    cameras = {f"P{k}": K @ np.c_[np.eye(3), [x, 0.0, 0.0]]
               for k, x in enumerate((0.0, -0.54, 0.06, -0.48))}
    return {**cameras, "Tr": Tr}


def drive_stats(poses: np.ndarray, points=None) -> dict:
    """Speed (m/frame) and rotation (deg/frame) of a drive, as in shared/kitti/README.md."""
    relative = relative_poses(poses)
    speed = np.linalg.norm(relative[:, :3, 3], axis=1)
    turn = np.degrees(rotation_angle(relative))
    stats = {"frames": len(poses), "length_m": round(float(speed.sum()), 2),
             "speed_m_per_frame": {"mean": round(float(speed.mean()), 3),
                                   "min": round(float(speed.min()), 3),
                                   "max": round(float(speed.max()), 3)},
             "turn_deg_per_frame": {"mean": round(float(turn.mean()), 3),
                                    "p99": round(float(np.percentile(turn, 99)), 3),
                                    "max": round(float(turn.max()), 3)}}
    if points is not None:
        stats["points_per_scan"] = {"mean": int(np.mean(points)), "min": int(np.min(points)),
                                    "max": int(np.max(points))}
    return stats


def _write_text(path: Path, text: str) -> None:
    """Write to a temporary name, then rename: never a half file."""
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    tmp.write_text(text)
    os.replace(tmp, path)


def sequence_stats(root, sequence) -> dict:
    """``drive_stats`` of a generated sequence, as its manifest records them."""
    folder = Path(root) / "sequences" / sequence_id(sequence)
    manifest = folder / MANIFEST
    if not manifest.is_file():
        raise SyntheticError(f"{folder}: no {MANIFEST} (the sequence is not generated yet)")
    return _read_json(manifest)["stats"]


if __name__ == "__main__":
    _worker()
