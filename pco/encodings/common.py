"""What every encoding shares: input checks, parameters from a config, loss statistics.

An encoding squeezes ~120k irregular points into a fixed array and loses some
of them on the way (outside the field of view or the grid, merged into one
pixel, or beyond the sampling budget). ``EncodingStats`` counts each kind of
loss so that notebook 02 can tabulate what each encoding keeps.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np


class EncodingError(ValueError):
    """Points of the wrong shape, or an encoding parameter out of range; the message names it."""


@dataclass(frozen=True)
class EncodingStats:
    """Where the points of one scan went.

    ``points`` = ``invalid`` + ``outside`` + ``kept`` + ``lost``: NaN/inf or zero-range
    points dropped, points outside the field of view / grid, points that survive in
    the output, points that lost their pixel (or cell slot) to another point.
    ``clipped`` of the kept ones lay beyond ``max_range`` and were clipped to it.
    ``cells`` pixels (or grid cells) of which ``empty`` hold nothing.
    """

    points: int
    invalid: int
    outside: int
    kept: int
    lost: int
    clipped: int
    cells: int
    empty: int

    @property
    def coverage(self) -> float:
        """Fraction of pixels (cells) that hold a point."""
        return 1.0 - self.empty / self.cells if self.cells else 0.0

    def as_row(self) -> dict:
        row = dataclasses.asdict(self)
        row["kept %"] = 100.0 * self.kept / self.points if self.points else 0.0
        row["empty %"] = 100.0 * self.empty / self.cells if self.cells else 0.0
        return row


def check_points(points, where: str = "points") -> np.ndarray:
    """(N, 3+) array-like -> (N, 3+) float32 array; EncodingError naming the shape otherwise."""
    arr = np.asarray(points)
    if arr.ndim != 2 or arr.shape[1] < 3:
        raise EncodingError(f"{where}: expected an (N, 3) or (N, 4) array, got shape {arr.shape}")
    if not np.issubdtype(arr.dtype, np.number):
        raise EncodingError(f"{where}: expected numbers, got dtype {arr.dtype}")
    return arr.astype(np.float32, copy=False)


def split_xyz(points: np.ndarray):
    """Contiguous x, y, z rows and the range; drops NaN/inf and zero-range points.

    One transposed copy makes every later pass contiguous (3x faster than strided
    columns); a point is valid iff its range is finite and positive, one test for all.
    Returns (xyz (3, M), r (M,), number dropped).
    """
    xyz = np.ascontiguousarray(points[:, :3].T)
    r = xyz[0] * xyz[0]
    r += xyz[1] * xyz[1]
    r += xyz[2] * xyz[2]
    np.sqrt(r, out=r)
    valid = (r > 0) & (r < np.inf)  # NaN fails both comparisons
    n_valid = int(np.count_nonzero(valid))
    if n_valid == len(r):
        return xyz, r, 0
    return xyz[:, valid], r[valid], len(r) - n_valid


def resolve(cfg, names: dict, given: dict, where: str) -> dict:
    """Parameters from a config object (``Config`` or ``EncodingConfig``) or from keywords.

    ``names`` maps keyword -> default. Passing a config together with a keyword
    that differs from its default is refused: say ``dataclasses.replace(cfg, ...)``.
    """
    if cfg is None:
        return dict(given)
    enc = getattr(cfg, "encoding", cfg)
    changed = [k for k, default in names.items() if given[k] != default]
    if changed:
        raise EncodingError(
            f"{where}: got both cfg and {', '.join(changed)}; pass one "
            f"(e.g. dataclasses.replace(cfg.encoding, {changed[0]}=...))"
        )
    out = {}
    for key in names:
        if not hasattr(enc, key):
            raise EncodingError(f"{where}: config {type(enc).__name__} has no field '{key}'")
        out[key] = getattr(enc, key)
    return out


def is_config(obj) -> bool:
    """True for a Config / EncodingConfig passed where a number was expected."""
    return dataclasses.is_dataclass(obj) and not isinstance(obj, type)


def positive_int(value, name: str) -> int:
    if isinstance(value, bool) or not float(value).is_integer() or int(value) < 1:
        raise EncodingError(f"{name}: expected a positive integer, got {value!r}")
    return int(value)


#: how a depth value is stored: the suite's 255 integer levels, or the same [0, 255] scale
#: unrounded (Section III-A: "normalized depth values to the range [0, 255]")
DEPTH_DTYPES = ("uint8", "float16")


def quantize_depth(r: np.ndarray, max_range: float, normalization: str,
                   dtype: str = "uint8") -> np.ndarray:
    """Range (m) -> depth value in [1, 255]; 0 stays free to mean "no return".

    inverse (the paper's choice, Section III-A): ``v = clip(255 * (1 - r / R), 1, 255)``,
    so near points are bright and anything at or beyond R is 1 (clipped, still a return).
    linear: ``v = clip(255 * r / R, 1, 255)``, far points bright.
    ``dtype`` uint8 rounds v to an integer, one step R / 255 (0.47 m at R = 120 m);
    float16 keeps it unrounded, steps of 2^-3 near 255 (0.06 m at R = 120 m) and finer below.
    """
    if dtype not in DEPTH_DTYPES:
        raise EncodingError(f"depth_dtype: expected one of {', '.join(DEPTH_DTYPES)}, "
                            f"got {dtype!r}")
    half = np.float32(0.5 if dtype == "uint8" else 0.0)  # + 0.5, then truncation: rounding
    if normalization == "inverse":
        v = r * np.float32(-255.0 / max_range)
        v += np.float32(255.0) + half
    elif normalization == "linear":
        v = r * np.float32(255.0 / max_range)
        v += half
    else:
        raise EncodingError(f"normalization: expected 'inverse' or 'linear', got {normalization!r}")
    np.clip(v, 1.0, 255.0, out=v)
    return v.astype(np.uint8 if dtype == "uint8" else np.float16)


def dequantize_depth(v: np.ndarray, max_range: float, normalization: str) -> np.ndarray:
    """uint8 depth value -> range (m), the inverse of ``quantize_depth`` (0 -> NaN)."""
    v = np.asarray(v, dtype=np.float32)
    if normalization == "inverse":
        r = max_range * (1.0 - v / 255.0)
    elif normalization == "linear":
        r = max_range * v / 255.0
    else:
        raise EncodingError(f"normalization: expected 'inverse' or 'linear', got {normalization!r}")
    return np.where(v > 0, r, np.nan).astype(np.float32)


def scatter_nearest(flat_index: np.ndarray, value: np.ndarray, size: int, normalization: str):
    """Nearest point wins per pixel, without sorting.

    With inverse normalization nearer means a larger value, so "nearest wins" is a
    per-pixel maximum (one ``np.maximum.at``); with linear it is a minimum over the
    non-zero values, done as a maximum of ``256 - v``. Values of 0 never win. The image
    has the values' dtype (uint8 or float16).
    """
    if normalization == "inverse":
        img = np.zeros(size, dtype=value.dtype)
        np.maximum.at(img, flat_index, value)
        return img
    # linear: a maximum of 256 - v, in a wider type (exact for uint8 and float16 alike)
    work = np.float32 if value.dtype == np.float16 else np.int16
    flipped = np.where(value > 0, 256 - value.astype(work), 0).astype(work)
    img = np.zeros(size, dtype=work)
    np.maximum.at(img, flat_index, flipped)
    nz = img > 0
    img[nz] = 256 - img[nz]
    return img.astype(value.dtype)
