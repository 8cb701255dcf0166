"""The encoded cache and the torch Dataset of consecutive pairs (``python -m pco convert``).

Encoding a 120k-point scan takes milliseconds, reading it from disk more; a
training run reads every scan 30 times. So each sequence is encoded once into
one memory-mappable ``.npy`` per sequence and encoding, next to a JSON sidecar
and the Velodyne-frame poses::

    cache/04-panoramic-<key>.npy          (N, H, W) uint8 (pointnet (N, n, 3) float32,
    cache/04-panoramic-<key>.json          pointgrid (N, 3K+1, X, Y, Z) float16)
    cache/04-panoramic-<key>.poses.npy     (N, 4, 4) float64, absent without ground truth
    cache/04-panoramic.latest.json         which key was built last (for PairDataset(dir))

``<key>`` hashes the encoding parameters and the identity of the source (root
path, scan count and bytes, newest scan and poses mtimes: ``pco.data.source_identity``):
a changed parameter or regenerated data never reuses a stale file. A drive whose scans
were removed once encoded (``data.cache_only``) keeps its key, and gets its scans back
before a cache it lacks is built. Conversion writes a hidden
``.partial.npy`` chunk by chunk from a process pool, records finished chunks in
a ``.progress.json``, and renames the file into place only when every chunk is
done: an interrupted run resumes from its last finished chunk and nothing half
written is ever taken as complete.
"""

from __future__ import annotations

import hashlib
import json
import multiprocessing
import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np
import torch

from pco.config.profile import Config, parse_sequences
from pco.config.progress import show_progress
from pco.data.kitti import KittiOdometry
from pco.data.pruned import restore_scans, source_identity
from pco.data.seeds import sequence_key
from pco.encodings import ENCODINGS, encode, output_spec
from pco.geometry import inverse, to_6dof

CACHE_VERSION = 1  # bump when the file layout or an encoding's meaning changes
CHUNK = 64  # scans per pool task: a few seconds of work, a fine grain for resuming
STORE_DTYPE = {"pointgrid": np.float16}  # halves the largest cache; [0, 1] values need no more


class CacheError(ValueError):
    """A cache file is missing, incomplete or does not match what was asked."""


def _json_write(path: Path, obj) -> None:
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    tmp.write_text(json.dumps(obj, indent=1))
    os.replace(tmp, path)


def cache_params(cfg, encoding: str) -> dict:
    """The cfg.encoding fields that decide the output of ``encoding``."""
    if encoding not in ENCODINGS:
        raise CacheError(f"encoding '{encoding}': unknown (known: {', '.join(ENCODINGS)})")
    enc = getattr(cfg, "encoding", cfg)
    return {name: getattr(enc, name) for name in ENCODINGS[encoding]}


def cache_stem(cfg: Config, encoding: str, sequence: str, corruption=None) -> tuple[str, dict]:
    """File stem ``SEQ-ENCODING-KEY`` (``SEQ-ENCODING-CORRUPTION-KEY`` for scans corrupted
    first, ``pco.data.corruptions``) and the sidecar fields that the key hashes."""
    ident = {"version": CACHE_VERSION, "encoding": encoding,
             "params": cache_params(cfg, encoding),
             "source": source_identity(cfg.data_root, sequence)}
    label = encoding
    if corruption is not None:  # only then: the clean caches keep their keys
        ident["corruption"] = [corruption.kind, corruption.level]
        label = f"{encoding}-{corruption.name}"
    key = hashlib.sha256(json.dumps(ident, sort_keys=True).encode()).hexdigest()[:12]
    return f"{ident['source']['sequence']}-{label}-{key}", ident


def _seed(sequence: str, frame: int) -> list[int]:
    """Per-scan seed of the random sampling: the same scan always gets the same sample."""
    return [sequence_key(sequence), int(frame)]


def _encode_chunk(root, sequence, encoding, enc_cfg, partial, start, stop, chunk_id,
                  corruption=None, sensor=None):
    """Pool task: encode scans [start, stop) straight into the partial memmap (each scan
    corrupted first when a corruption is given, seeded by its sequence and frame)."""
    seq = KittiOdometry(root, sequence)
    scans = seq
    if corruption is not None:
        from pco.data.corruptions import CorruptedSequence

        scans = CorruptedSequence(seq, corruption, sensor)
    out = np.load(partial, mmap_mode="r+")
    for i in range(start, stop):
        out[i] = encode(encoding, scans[i], enc_cfg, seed=_seed(seq.sequence, int(seq.frames[i])))
    out.flush()
    del out
    return chunk_id


def build_cache(cfg: Config, encoding: str = "panoramic", sequences=None, *, workers=None,
                progress: bool | None = None, cache_dir=None, chunk: int = CHUNK,
                corruption=None) -> dict[str, Path]:
    """Encode each sequence once (or reuse its complete cache); {sequence: .npy path}.

    ``sequences`` defaults to ``cfg.drives``; ``workers`` to every core (1 runs
    in this process); ``cache_dir`` to ``cfg.cache_dir``; ``progress`` (a bar per
    sequence encoded) to a terminal or Jupyter (``pco.config.progress``). ``corruption``: a
    ``pco.data.corruptions.Corruption`` applied to every scan before it is encoded (its own
    cache file beside the clean one).
    """
    cache_dir = Path(cache_dir or cfg.cache_dir)
    cache_dir.mkdir(parents=True, exist_ok=True)
    if isinstance(sequences, str):
        sequences = parse_sequences(sequences)
    workers = int(workers or os.cpu_count() or 1)
    out = {}
    for sequence in sequences or cfg.drives:
        stem, ident = cache_stem(cfg, encoding, sequence, corruption)
        if not _cached(cache_dir, stem) and restore_scans(cfg, sequence, progress):
            stem, ident = cache_stem(cfg, encoding, sequence, corruption)  # keyed by the new scans
        final = cache_dir / f"{stem}.npy"
        if not _cached(cache_dir, stem):
            _convert(cfg, encoding, ident, cache_dir, stem, workers, progress, chunk, corruption)
        if corruption is None:  # PairDataset(folder) reads the clean cache built last
            _json_write(cache_dir / f"{ident['source']['sequence']}-{encoding}.latest.json",
                        {"stem": stem})
        out[ident["source"]["sequence"]] = final
    return out


def _cached(cache_dir: Path, stem: str) -> bool:
    """Whether the cache ``stem`` is complete: its array and its sidecar."""
    return (cache_dir / f"{stem}.npy").is_file() and (cache_dir / f"{stem}.json").is_file()


def _convert(cfg, encoding, ident, cache_dir: Path, stem: str, workers, progress, chunk,
             corruption=None):
    from tqdm.auto import tqdm

    seq = KittiOdometry(cfg.data_root, ident["source"]["sequence"])
    n = len(seq)
    shape, dtype = output_spec(encoding, cfg)
    dtype = np.dtype(STORE_DTYPE.get(encoding, dtype))
    partial = cache_dir / f".{stem}.partial.npy"
    marker = cache_dir / f".{stem}.progress.json"
    chunks = [[a, min(a + chunk, n)] for a in range(0, n, chunk)]
    done: set[int] = set()
    if partial.is_file() and marker.is_file():
        state = json.loads(marker.read_text())
        if state.get("chunks") == chunks:  # same split: resume where it stopped
            done = set(state["done"])
    if not done:
        np.lib.format.open_memmap(partial, mode="w+", dtype=dtype, shape=(n, *shape)).flush()
        _json_write(marker, {"chunks": chunks, "done": []})
    todo = [c for c in range(len(chunks)) if c not in done]
    t0 = time.perf_counter()
    bar = tqdm(total=n, initial=sum(b - a for c, (a, b) in enumerate(chunks) if c in done),
               desc=f"encode {stem}", unit="scan", disable=not show_progress(progress))
    jobs = [(str(cfg.data_root), seq.sequence, encoding, cfg.encoding, str(partial), *chunks[c], c,
             corruption, cfg.sensor) for c in todo]

    def finished(c):
        done.add(c)
        _json_write(marker, {"chunks": chunks, "done": sorted(done)})
        bar.update(chunks[c][1] - chunks[c][0])

    try:
        if workers <= 1 or len(jobs) <= 1:
            for job in jobs:
                finished(_encode_chunk(*job))
        else:
            ctx = multiprocessing.get_context("fork" if "fork" in
                                              multiprocessing.get_all_start_methods() else "spawn")
            with ProcessPoolExecutor(min(workers, len(jobs)), mp_context=ctx) as pool:
                for fut in as_completed([pool.submit(_encode_chunk, *job) for job in jobs]):
                    finished(fut.result())
    finally:
        bar.close()
    seconds = time.perf_counter() - t0
    if seq.poses is not None:
        tmp = cache_dir / f".{stem}.poses.tmp.npy"
        np.save(tmp, seq.poses)
        os.replace(tmp, cache_dir / f"{stem}.poses.npy")
    meta = dict(ident, stem=stem, shape=[n, *shape], dtype=dtype.name,
                frames=[int(f) for f in seq.frames], has_poses=seq.poses is not None,
                encoded_scans=sum(chunks[c][1] - chunks[c][0] for c in todo),
                seconds=round(seconds, 3), workers=workers)
    _json_write(cache_dir / f"{stem}.json", meta)
    os.replace(partial, cache_dir / f"{stem}.npy")  # the complete file appears last
    marker.unlink()


def open_cache(cache, sequence: str, encoding: str, corruption=None
               ) -> tuple[np.ndarray, dict, np.ndarray | None]:
    """(memmap of the encoded scans, sidecar, poses or None) of one sequence.

    ``cache`` is a ``Config`` (the file of exactly its parameters and data, corrupted by
    ``corruption`` if given) or a cache directory (the clean file ``build_cache`` wrote
    last for this sequence and encoding).
    """
    if isinstance(cache, Config):
        cache_dir = cache.cache_dir
        stem = cache_stem(cache, encoding, sequence, corruption)[0]
    else:
        if corruption is not None:
            raise CacheError("open_cache: a corrupted cache is found through a Config")
        cache_dir = Path(cache)
        latest = cache_dir / f"{sequence}-{encoding}.latest.json"
        if not latest.is_file():
            raise CacheError(f"{latest}: no {encoding} cache of sequence {sequence} in "
                             f"{cache_dir}; run `python -m pco convert --encoding {encoding} "
                             f"--sequences {sequence}` first")
        stem = json.loads(latest.read_text())["stem"]
    path, side = cache_dir / f"{stem}.npy", cache_dir / f"{stem}.json"
    if not (path.is_file() and side.is_file()):
        raise CacheError(f"{path}: missing or incomplete; run `python -m pco convert "
                         f"--encoding {encoding} --sequences {sequence}` (it resumes)")
    meta = json.loads(side.read_text())
    data = np.load(path, mmap_mode="r")
    if list(data.shape) != meta["shape"]:
        raise CacheError(f"{path}: shape {data.shape} but its sidecar says {meta['shape']}")
    poses_path = cache_dir / f"{stem}.poses.npy"
    poses = np.load(poses_path) if meta["has_poses"] else None
    return data, meta, poses


class PairDataset(torch.utils.data.Dataset):
    """(x, y) of consecutive scans i, i + skip from the encoded cache (Section IV).

    ``skip`` may be a list of frame skips ([1, 2, 3]): the items of every skip side by side
    (those of ``skip[0]`` first), each pair with its own true relative pose. A street seen
    at several speeds cannot be told apart by its look alone, so a model trained on them
    has to measure the motion (the frame-skip pairs of learned odometry, e.g. UnDeepVO).

    x: the two encodings stacked: panoramic (2, H, W) float32 in [0, 1] (uint8 / 255),
    pointnet (2, n, 3), pointgrid (2C, X, Y, Z) (the two grids' channels concatenated).
    y: ``to_6dof(inv(T_i) @ T_{i+skip})`` float32 ``[t (m), euler xyz (rad)]``.
    ``reverse_aug`` appends every item reversed (x swapped, y of the inverse motion),
    doubling the length. ``window=T`` (DeepVO) gives T consecutive pairs: x (T, ...),
    y (T, 6). ``cache``: a Config (default sequences: its training split) or a directory.
    ``corruption``: the pairs of the scans corrupted first (``pco.data.corruptions``).
    """

    def __init__(self, cache, sequences=None, encoding="panoramic", skip=1, reverse_aug=False,
                 window=1, corruption=None):
        if sequences is None:
            if not isinstance(cache, Config):
                raise CacheError("PairDataset: give sequences when cache is a directory")
            sequences = cache.data.train
        if isinstance(sequences, str):
            sequences = parse_sequences(sequences)
        skips = [int(k) for k in np.atleast_1d(skip)]
        if not skips or min(skips) < 1 or int(window) < 1 or len(set(skips)) < len(skips):
            raise CacheError(f"PairDataset: skip ({skip}) must be distinct frame skips >= 1 "
                             f"and window ({window}) >= 1")
        self.encoding, self.skip, self.window = encoding, skips[0], int(window)
        self.skips = skips
        self.reverse_aug = bool(reverse_aug)
        self.sequences = [f"{int(s):02d}" if str(s).isdigit() else str(s) for s in sequences]
        self._data, self._meta, self._poses, self._fwd, self._bwd = [], [], [], [], []
        starts = []
        for k, seq in enumerate(self.sequences):
            data, meta, poses = open_cache(cache, seq, encoding, corruption)
            if poses is None:
                raise CacheError(f"sequence {seq}: no ground-truth poses, so no targets")
            fwd, bwd = {}, {}
            for sk in skips:  # targets of the pairs (i, i + sk), indexed by i
                a, b = poses[:-sk], poses[sk:]
                fwd[sk] = to_6dof(inverse(a) @ b).astype(np.float32)
                bwd[sk] = to_6dof(inverse(b) @ a).astype(np.float32)
            self._fwd.append(fwd)
            self._bwd.append(bwd)
            if self._data and data.shape[1:] != self._data[0].shape[1:]:
                raise CacheError(f"sequence {seq}: encoded shape {data.shape[1:]} differs from "
                                 f"sequence {self.sequences[0]}'s {self._data[0].shape[1:]}")
            self._data.append(data)
            self._meta.append(meta)
            self._poses.append(poses)
        if not self.sequences:
            raise CacheError("PairDataset: no sequences given")
        for sk in skips:  # rows (sequence, first scan, skip): skip[0]'s items first
            for k, data in enumerate(self._data):
                n_items = max(len(data) - self.window * sk, 0)
                starts.append(np.stack([np.full(n_items, k), np.arange(n_items),
                                        np.full(n_items, sk)], 1))
        self._items = np.concatenate(starts)
        self._scale = np.float32(1 / 255) if encoding == "panoramic" else None
        self._steps = np.arange(self.window + 1)

    def __len__(self) -> int:
        return len(self._items) * (2 if self.reverse_aug else 1)

    def _gather(self, index: np.ndarray):
        """Stored x (B, [T,] 2, ...) and float32 y (B, [T,] 6) of items ``index``, vectorized."""
        size, n = len(self), len(self._items)
        bad = (index < -size) | (index >= size)
        if bad.any():
            raise IndexError(f"PairDataset index {index[bad][0]} out of range ({size} items)")
        index = index % size
        reverse = index >= n
        k, start, skip = self._items[np.where(reverse, index - n, index)].T
        frames = start[:, None] + self._steps * skip[:, None]  # (B, T + 1) rows, in time order
        lower = frames[:, :-1]  # pair t joins rows lower[t] and lower[t] + skip
        frames = np.where(reverse[:, None], frames[:, ::-1], frames)
        lower = np.where(reverse[:, None], lower[:, ::-1], lower)
        first = self._data[0]
        scans = np.empty((len(index), self.window + 1, *first.shape[1:]), dtype=first.dtype)
        y = np.empty((len(index), self.window, 6), dtype=np.float32)
        for kk in (k[:1] if len(k) == 1 else np.unique(k)):  # one read per sequence
            sel = slice(None) if len(k) == 1 else k == kk
            scans[sel] = self._data[kk][frames[sel].ravel()].reshape(-1, *scans.shape[1:])
        for kk, sk in np.unique(np.stack([k, skip], 1), axis=0):  # targets per skip
            one = (k == kk) & (skip == sk)
            y[one] = np.where(reverse[one, None, None], self._bwd[kk][sk][lower[one]],
                              self._fwd[kk][sk][lower[one]])
        if self.encoding == "pointgrid":  # the two grids' channels side by side
            x = np.concatenate([scans[:, :-1], scans[:, 1:]], axis=2)
        else:
            x = np.stack([scans[:, :-1], scans[:, 1:]], axis=2)
        return (x[:, 0], y[:, 0]) if self.window == 1 else (x, y)

    def __getitem__(self, index):
        """One item (x, y); a list or array of indices gives the batch (X (B, ...), Y (B, ...)).

        The batch form is the fast path: ``DataLoader(ds, sampler=BatchSampler(...),
        batch_size=None)`` gathers the stored arrays once and converts them once.
        """
        x, y = self._gather(np.atleast_1d(np.asarray(index, dtype=np.int64)).ravel())
        if self._scale is not None:  # uint8 -> [0, 1]
            x = np.multiply(x, self._scale, dtype=np.float32)
        x = torch.from_numpy(x.astype(np.float32, copy=False))
        y = torch.from_numpy(y)
        return (x[0], y[0]) if np.ndim(index) == 0 else (x, y)

    def __getitems__(self, indices):
        """What ``DataLoader(batch_size=B)`` calls: one vectorized gather, then B samples."""
        x, y = self[list(indices)]
        return list(zip(x, y))

    @property
    def input_shape(self) -> tuple[int, ...]:
        """One sample's x shape without the batch axis (what ``pco.models.build`` needs)."""
        return tuple(self[0][0].shape)

    def _k(self, sequence) -> int:
        sequence = f"{int(sequence):02d}" if str(sequence).isdigit() else str(sequence)
        if sequence not in self.sequences:
            raise CacheError(f"sequence {sequence} is not in this dataset ({self.sequences})")
        return self.sequences.index(sequence)

    def poses(self, sequence) -> np.ndarray:
        """Ground-truth Velodyne-frame poses (N, 4, 4) of every cached scan of ``sequence``."""
        return self._poses[self._k(sequence)]

    def frame_indices(self, sequence) -> np.ndarray:
        """KITTI scan index of every cached scan of ``sequence``."""
        return np.asarray(self._meta[self._k(sequence)]["frames"])

    def pairs(self, sequence, skip: int | None = None) -> np.ndarray:
        """(M, 2) cache indices (i, i + skip) of the forward items of ``sequence``, in order
        (``skip`` default: the first of the dataset's skips)."""
        skip = self.skip if skip is None else int(skip)
        start = self._items[self.indices(sequence, skip), 1]
        return np.stack([start, start + skip], 1)

    def relative_poses(self, sequence) -> np.ndarray:
        """(M, 4, 4) ground truth ``inv(T_i) @ T_{i+skip}`` of the forward items (window 1)."""
        p, (i, j) = self.poses(sequence), self.pairs(sequence).T
        return inverse(p[i]) @ p[j]

    def distances(self, items: np.ndarray) -> np.ndarray:
        """How far (m) the car moves between the two scans of forward items ``items``."""
        k, start, skip = self._items[items].T
        out = np.empty(len(items), dtype=np.float32)
        for kk, sk in np.unique(np.stack([k, skip], 1), axis=0):
            one = (k == kk) & (skip == sk)
            out[one] = np.linalg.norm(self._fwd[kk][sk][start[one], :3], axis=1)
        return out

    def indices(self, sequence, skip: int | None = None) -> np.ndarray:
        """Dataset indices of the forward items of ``sequence`` at ``skip`` (default: the
        first of the dataset's skips; predict these in order)."""
        skip = self.skip if skip is None else int(skip)
        if skip not in self.skips:
            raise CacheError(f"skip {skip} is not one of this dataset's ({self.skips})")
        return np.flatnonzero((self._items[:, 0] == self._k(sequence))
                              & (self._items[:, 2] == skip))
