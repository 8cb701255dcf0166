"""KITTI odometry reader: scans, poses, calibration and times.

The layout (the "odometry data set (velodyne laser data)", "calibration files"
and "ground truth poses" archives of cvlibs.net, unpacked into one folder)::

    ROOT/
      sequences/XX/velodyne/NNNNNN.bin   N x 4 float32: x, y, z, reflectance
      sequences/XX/calib.txt             P0..P3 and Tr (Velodyne -> camera 0), 3x4 row-major
      sequences/XX/times.txt             one timestamp (s) per scan
      poses/XX.txt                       N x 12: camera-0 pose in camera-0 frame of scan 0

KITTI's poses are of camera 0 (x right, y down, z forward). Inside pco every
pose is in the Velodyne frame (x forward, y left, z up); this module is the only
place that converts: ``T_velo = inv(Tr) @ T_cam @ Tr`` and back.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from pco.config.profile import relative_path


class KittiError(ValueError):
    """A KITTI file or folder is missing or malformed; the message names it."""


#: in a sequence's velodyne/: its scans were removed once encoded (``pco.data.pruned``); it
#: records how many there were and the identity their caches were keyed by
PRUNED = ".pco-pruned.json"


def read_scan(path: str | os.PathLike) -> np.ndarray:
    """One Velodyne scan: (N, 4) float32 x, y, z, reflectance."""
    path = Path(path)
    if not path.is_file():
        raise KittiError(f"scan {path}: no such file")
    size = path.stat().st_size
    if size % 16:
        raise KittiError(
            f"scan {path.name}: {size:,} bytes is not a multiple of 16 (4 float32 per point)"
        )
    points = np.fromfile(path, dtype=np.float32).reshape(-1, 4)
    if not np.isfinite(points).all():  # whole-array check is 100x cheaper than per row
        bad = ~np.isfinite(points).all(axis=1)
        raise KittiError(
            f"scan {path.name}: {int(bad.sum()):,} of {len(points):,} points hold NaN or inf "
            f"(first at point {int(np.argmax(bad))})"
        )
    return points


def write_scan(path: str | os.PathLike, points: np.ndarray) -> None:
    """Write (N, 4) points as KITTI float32, atomically (temporary name, then rename)."""
    points = np.asarray(points, dtype=np.float32)
    if points.ndim != 2 or points.shape[1] != 4:
        raise KittiError(f"scan {Path(path).name}: expected (N, 4) points, got {points.shape}")
    _atomic_write(Path(path), points.tobytes())


def read_poses(path: str | os.PathLike) -> np.ndarray:
    """A KITTI poses file -> (N, 4, 4) float64, in the frame the file uses (camera 0)."""
    path = Path(path)
    if not path.is_file():
        raise KittiError(f"poses {path}: no such file")
    rows = []
    for lineno, line in enumerate(path.read_text().splitlines(), start=1):
        if not line.strip():
            continue
        try:
            values = [float(v) for v in line.split()]
        except ValueError:
            raise KittiError(f"poses {path.name}, line {lineno}: not all numbers") from None
        if len(values) != 12:
            raise KittiError(
                f"poses {path.name}, line {lineno}: {len(values)} numbers, expected 12 "
                "(a row-major 3x4 [R|t])"
            )
        rows.append(values)
    poses = np.tile(np.eye(4), (len(rows), 1, 1))
    if rows:
        poses[:, :3, :] = np.asarray(rows).reshape(-1, 3, 4)
    if not np.isfinite(poses).all():
        raise KittiError(f"poses {path.name}: holds NaN or inf")
    return poses


def write_poses(path: str | os.PathLike, poses: np.ndarray) -> None:
    """(N, 4, 4) -> KITTI format (12 floats a line), atomically. Pass camera-frame poses."""
    poses = np.asarray(poses, dtype=np.float64)
    if poses.ndim != 3 or poses.shape[1:] != (4, 4):
        raise KittiError(f"poses {Path(path).name}: expected (N, 4, 4), got {poses.shape}")
    lines = [" ".join(f"{v:.9e}" for v in T[:3, :].reshape(-1)) for T in poses]
    _atomic_write(Path(path), ("\n".join(lines) + "\n").encode())


def read_calib(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """calib.txt -> {"Tr": 4x4, "P0": 3x4, ...}. ``Tr`` (Velodyne -> camera 0) is required."""
    path = Path(path)
    if not path.is_file():
        raise KittiError(f"calib {path}: no such file")
    calib: dict[str, np.ndarray] = {}
    for lineno, line in enumerate(path.read_text().splitlines(), start=1):
        if not line.strip():
            continue
        key, sep, rest = line.partition(":")
        if not sep:
            raise KittiError(f"calib {path}, line {lineno}: expected 'KEY: numbers'")
        try:
            values = np.array([float(v) for v in rest.split()])
        except ValueError:
            raise KittiError(f"calib {path}, line {lineno}: '{key}' holds non-numbers") from None
        if values.size != 12:
            raise KittiError(f"calib {path}, line {lineno}: '{key}' has {values.size} numbers, not 12")
        calib[key.strip()] = values.reshape(3, 4)
    if "Tr" not in calib:
        raise KittiError(
            f"calib {path}: no 'Tr:' line (the Velodyne -> camera transform). It is in the "
            "calib.txt of the odometry calibration archive (data_odometry_calib.zip), "
            "not the one in the colour or grey image archives."
        )
    calib["Tr"] = np.vstack([calib["Tr"], [0.0, 0.0, 0.0, 1.0]])
    return calib


def write_calib(path: str | os.PathLike, calib: dict[str, np.ndarray]) -> None:
    """Write a calib.txt (P0..P3 first when present, then Tr), atomically."""
    lines = [
        f"{key}: " + " ".join(f"{v:.12e}" for v in np.asarray(m)[:3, :].reshape(-1))
        for key, m in sorted(calib.items(), key=lambda kv: (kv[0] == "Tr", kv[0]))
    ]
    _atomic_write(Path(path), ("\n".join(lines) + "\n").encode())


def camera_to_velodyne(poses: np.ndarray, Tr: np.ndarray) -> np.ndarray:
    """Camera-0 poses -> Velodyne-frame poses: ``inv(Tr) @ P @ Tr``.

    A general inverse, not R^T: KITTI's Tr is printed to 7 digits and its
    rotation is orthonormal only to ~1e-7, which R^T would turn into drift.
    """
    return np.linalg.inv(Tr) @ np.asarray(poses) @ Tr


def velodyne_to_camera(poses: np.ndarray, Tr: np.ndarray) -> np.ndarray:
    """Velodyne-frame poses -> camera-0 poses (for KITTI-format results): ``Tr @ T @ inv(Tr)``."""
    return Tr @ np.asarray(poses) @ np.linalg.inv(Tr)


def _atomic_write(path: Path, data: bytes) -> None:
    """Write to a temporary name beside the target, then rename: never a half file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def _read_pruned(path: Path) -> dict | None:
    """A pruned sequence's record (``PRUNED``), None where its scans are there."""
    if not path.is_file():
        return None
    try:
        record = json.loads(path.read_text())
        if int(record["scans"]) < 1 or not isinstance(record["identity"], dict):
            raise ValueError("no scan count or identity")
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise KittiError(f"{path}: not a record of removed scans ({exc}); delete it and "
                         "simulate the sequence again") from None
    return record


class KittiOdometry:
    """One sequence of a KITTI-layout dataset (real or simulated).

    ``len(seq)`` scans; ``seq[i]`` -> (N, 4) float32 points; ``seq.poses`` ->
    (len, 4, 4) Velodyne-frame poses (``None`` for sequences 11-21, which have
    no ground truth); ``seq.calib``; ``seq.times`` (s). ``frames`` selects a
    subset (a slice, a range or a list of scan indices). ``seq.pruned``: the record of a
    sequence whose scans were removed once encoded (``pco.data.pruned``; its poses, times and
    calibration stay, reading a scan raises KittiError), else None.
    """

    def __init__(self, root: str | os.PathLike, sequence: str | int, frames=None):
        self.root = Path(root)
        self.sequence = f"{int(sequence):02d}" if str(sequence).isdigit() else str(sequence)
        self.path = self.root / "sequences" / self.sequence
        if not self.path.is_dir():
            seq_dir = self.root / "sequences"
            there = sorted(p.name for p in seq_dir.iterdir()) if seq_dir.is_dir() else []
            raise KittiError(
                f"sequence {self.sequence}: no folder {self.path} "
                + (f"(sequences there: {', '.join(there)})" if there else
                   f"({seq_dir} is missing: is {self.root} the folder holding sequences/ and poses/?)")
            )
        velodyne = self.path / "velodyne"
        if not velodyne.is_dir():
            raise KittiError(f"sequence {self.sequence}: no folder {velodyne}")
        self.pruned = _read_pruned(velodyne / PRUNED)
        if self.pruned is not None:  # the scans' names, for their count; reading one says why not
            all_files = [velodyne / f"{i:06d}.bin" for i in range(self.pruned["scans"])]
        else:
            all_files = sorted(velodyne.glob("*.bin"))
        if not all_files:
            raise KittiError(f"sequence {self.sequence}: {velodyne} holds no .bin scans")
        index = np.arange(len(all_files))
        self.frames = index if frames is None else index[frames]
        self.files = [all_files[i] for i in self.frames]
        self.calib = read_calib(self.path / "calib.txt")
        self.Tr = self.calib["Tr"]
        self.times = self._read_times(len(all_files))[self.frames]
        self.poses = self._read_velodyne_poses(len(all_files))

    def _read_times(self, n: int) -> np.ndarray:
        path = self.path / "times.txt"
        if not path.is_file():
            return np.arange(n) / 10.0  # KITTI's Velodyne turns at 10 Hz
        try:
            times = np.loadtxt(path, ndmin=1, dtype=np.float64)
        except ValueError as exc:
            raise KittiError(f"times {path}: {exc}") from None
        if len(times) != n:
            raise KittiError(f"times {path}: {len(times)} timestamps for {n} scans")
        return times

    def _read_velodyne_poses(self, n: int) -> np.ndarray | None:
        path = self.root / "poses" / f"{self.sequence}.txt"
        if not path.is_file():
            return None  # test sequences 11-21 have no public ground truth
        poses = read_poses(path)
        if len(poses) < n:
            raise KittiError(f"poses {path}: {len(poses)} poses for {n} scans in {self.path}")
        return camera_to_velodyne(poses[self.frames], self.Tr)

    def __len__(self) -> int:
        return len(self.files)

    def __getitem__(self, i: int) -> np.ndarray:
        if self.pruned is not None:
            raise KittiError(f"sequence {self.sequence}: its scans were removed once encoded "
                             f"({self.path / 'velodyne' / PRUNED}; data.cache_only); "
                             "pco.data.restore_scans(cfg, sequence) writes them again")
        return read_scan(self.files[i])

    def __iter__(self):
        return (self[i] for i in range(len(self)))

    def __repr__(self) -> str:
        gt = "with" if self.poses is not None else "without"
        return (f"KittiOdometry({relative_path(self.root)!r}, {self.sequence!r}: {len(self)} "
                f"scans {gt} poses)")
