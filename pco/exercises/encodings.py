"""The exercises of notebook 02-encodings: each judge computes what is right from the inputs the
notebook passes it (see ``pco.exercises``).

All three encode one scan, ``points`` ((N, 3+) Velodyne-frame x, y, z ...), with the panoramic
projection of Eqs. (1)-(4) as ``pco.encodings.panoramic`` computes it, at the settings of
``encoding``: the profile's ``cfg.encoding`` or a dict of ``panoramic``'s keywords (height, width,
fov_up, fov_down, max_range, normalization).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from pco import encodings as enc
from pco.encodings.panoramic import DEFAULTS
from pco.exercises import exercise

#: the settings of the panoramic projection an exercise reads from ``encoding`` (the rest:
#: ``panoramic``'s defaults)
VIEW = tuple(DEFAULTS)
#: 02.2: depth levels; a mean of whole levels, a return at the half-range border aside
STEP_ATOL = 1.0
#: 02.3: the two image sizes, rows x columns (the paper profile's and the quick profile's)
SIZES = {"64x1800": (64, 1800), "16x256": (16, 256)}
#: 02.3: a by-hand projection in float64 may put the rare point on a pixel border elsewhere
COVERAGE_ATOL, KEPT_RTOL = 2e-3, 5e-3


class Choice:
    """What a prediction made of words is compared with: equal to a string or a tuple/list of
    strings holding the same words, whatever their case (shown as the words)."""

    def __init__(self, *words: str):
        self.words = tuple(w.lower() for w in words)

    def __eq__(self, other) -> bool:
        given = (other,) if isinstance(other, str) else other
        try:
            return tuple(str(w).strip().lower() for w in given) == self.words
        except TypeError:
            return False

    __hash__ = None

    def __str__(self) -> str:
        return ", ".join(self.words)


def _view(encoding, **changes) -> dict:
    """``panoramic``'s keywords from a config or a dict, with ``changes`` applied."""
    get = encoding.get if isinstance(encoding, Mapping) else (
        lambda key, default=None: getattr(encoding, key, default))
    view = {key: get(key) for key in VIEW if get(key) is not None}
    return {**DEFAULTS, **view, **changes}


def _image(answer, shape) -> np.ndarray | str:
    """The answer as a float image of ``shape``, or a hint saying what is off."""
    try:
        a = np.asarray(answer)
        a = a.astype(np.float64) if a.dtype != object else None
    except (TypeError, ValueError):
        a = None
    if a is None:
        return f"give the image, an array of shape {shape}; got a {type(answer).__name__}"
    if a.shape == shape[::-1] and shape[0] != shape[1]:
        return f"the image is transposed: {shape[0]} rows (elevation) by {shape[1]} columns"
    if a.shape != shape:
        return f"give the image, an array of shape {shape} (rows, columns); got {a.shape}"
    return a


def _cut(points, right: bool = True, below: bool = True, both: bool = True) -> np.ndarray:
    p = np.asarray(points)
    side = p[:, 1] < 0 if right else p[:, 1] > 0
    level = p[:, 2] < 0 if below else p[:, 2] > 0
    return p[(side & level) if both else (side | level)]


def _horizon_row(view) -> int:
    """Eq. (4') at elevation 0: the row holding the horizon."""
    return int(math.floor(view["fov_up"] / ((view["fov_up"] - view["fov_down"]) / view["height"])))


def _black(image, view) -> Choice:
    """Which half of the columns and which rows of ``image`` hold no return."""
    W, h = view["width"], _horizon_row(view)
    left, right = not image[:, : W // 2].any(), not image[:, W // 2:].any()
    top = h > 0 and not image[:h].any()
    bottom = h + 1 < view["height"] and not image[h + 1:].any()
    return Choice("left" if left and not right else "right" if right and not left else "neither",
                  "top" if top and not bottom else "bottom" if bottom and not top else "neither")


def _why_quarter(answer, points, encoding) -> str:
    view = _view(encoding)
    W, h = view["width"], _horizon_row(view)
    above = ("no row lies above it" if h == 0 else "row 0 above it goes black" if h == 1
             else f"rows 0 to {h - 1} above it go black")
    return (f"right of the car is theta < 0, so pi - theta > pi: columns {W // 2} to {W - 1}, "
            f"the right half, and columns 0 to {W // 2 - 1} go black; below the sensor is "
            f"phi < 0: rows from the horizon row {h} down, and {above}. The middle column "
            "looks straight ahead, the edges behind.")


@exercise("02.1", "which part of the image is left, which is up?", why=_why_quarter,
          predicted=lambda answer, points, encoding: _black(np.asarray(answer), _view(encoding)))
def quarter(answer, points, encoding):
    """Right: the panoramic image (rows x columns, values as ``panoramic`` gives them) of the
    points of ``points`` to the car's right (y < 0) and below the sensor (z < 0), at the
    settings of ``encoding``; equal pixel for pixel."""
    view = _view(encoding)
    a = _image(answer, (view["height"], view["width"]))
    if isinstance(a, str):
        return a
    if np.array_equal(a, enc.panoramic(_cut(points), **view)):
        return None
    slips = {
        "the left of the car (y > 0): the car's right is y < 0 (the Velodyne's y points left)":
            _cut(points, right=False),
        "points above the sensor (z > 0): below it is z < 0": _cut(points, below=False),
        "the left of the car and above the sensor: keep y < 0 and z < 0":
            _cut(points, right=False, below=False),
        "points right of the car OR below the sensor: keep those that are both (&, not |)":
            _cut(points, both=False),
        "every point: keep only those right of the car (y < 0) and below the sensor (z < 0)":
            np.asarray(points)}
    for hint, cloud in slips.items():
        if np.array_equal(a, enc.panoramic(cloud, **view)):
            return f"this is the image of {hint}"
    return ("compare your image with panoramic(points[(y < 0) & (z < 0)]) at the profile's "
            "settings: which columns and rows hold returns?")


def _steps(points, encoding, far_only: bool = True, upward: bool = True) -> dict:
    """02.2: the mean value under each normalization of the returns right below an empty pixel
    (``upward=False``: right above one) whose range exceeds half the maximum (``far_only``)."""
    view = _view(encoding)
    inverse = enc.panoramic(points, **{**view, "normalization": "inverse"}).astype(float)
    linear = enc.panoramic(points, **{**view, "normalization": "linear"}).astype(float)
    empty, filled = inverse == 0, inverse > 0
    if upward:   # an empty pixel, the return right below it
        edge, below = empty[:-1] & filled[1:], np.s_[1:]
    else:        # a return, the empty pixel right below it
        edge, below = filled[:-1] & empty[1:], np.s_[:-1]
    if far_only:
        edge &= linear[below] > 127
    out = {name: float(img[below][edge].mean()) if edge.any() else math.nan
           for name, img in (("inverse", inverse), ("linear", linear))}
    return {**out, "edges": int(edge.sum())}


def _steps_given(answer) -> dict | str:
    if hasattr(answer, "to_dict") and not isinstance(answer, Mapping):
        answer = answer.to_dict()
    if not isinstance(answer, Mapping):
        return ('give a dict {"inverse": step, "linear": step} (or a pandas Series): the mean '
                "value of the far returns right below an empty pixel; got a "
                f"{type(answer).__name__}")
    if sorted(map(str, answer)) != ["inverse", "linear"]:
        return f'the keys are "inverse" and "linear"; got {sorted(map(str, answer))}'
    try:
        return {k: float(answer[k]) for k in ("inverse", "linear")}
    except (TypeError, ValueError):
        return "each step is one number, in depth levels (0-255)"


def _same_steps(given: dict, want: dict) -> bool:
    return all(np.isclose(given[k], want[k], atol=STEP_ATOL, equal_nan=True)
               for k in ("inverse", "linear"))


def _why_steps(answer, points, encoding) -> str:
    s = _steps(points, encoding)
    return (f"at the {s['edges']} far edges the step from no return (0) to the return is "
            f"{s['inverse']:.0f} levels under inverse normalization, a dark far return next to "
            f"the empty pixel, so 'no return' reads as 'very far'; under linear it is "
            f"{s['linear']:.0f} levels, a bright edge, as if the empty pixel lay right at the "
            "sensor. The depths are the same: linear is 255 minus inverse, within a level.")


def _darker(answer, points, encoding) -> str:
    s = _steps_given(answer)
    return "inverse" if s["inverse"] < s["linear"] else "linear"


@exercise("02.2", "linear against inverse depth normalization", why=_why_steps,
          predicted=_darker)
def normalization_steps(answer, points, encoding):
    """Right: for each normalization, the mean value of the returns lying right below an empty
    pixel (no return: 0) whose range exceeds half ``max_range`` (a linear value above 127), at
    the settings of ``encoding``: {"inverse": .., "linear": ..} in levels, within one level."""
    given = _steps_given(answer)
    if isinstance(given, str):
        return given
    want = _steps(points, encoding)
    if _same_steps(given, want):
        return None
    if _same_steps({"inverse": given["linear"], "linear": given["inverse"]}, want):
        return ("the two are swapped: under inverse normalization near points are bright, so a "
                "far return is dark (a small value)")
    if _same_steps(given, _steps(points, encoding, far_only=False)):
        return ("that counts every empty pixel above a return; keep only those above a return "
                "beyond half the maximum range (linear value > 127)")
    if _same_steps(given, _steps(points, encoding, upward=False)):
        return ("those are returns right above an empty pixel; the edge is an empty pixel "
                "(row r) right above a return (row r + 1): rows run downwards")
    if given["inverse"] + given["linear"] and np.isclose(given["inverse"] + given["linear"], 255,
                                                         atol=2 * STEP_ATOL):
        return ("the two add up to 255, as they should, but they are not the mean at the far "
                "edges: an empty pixel right above a return beyond half the range")
    return ("compare with the returns right below an empty pixel (image[:-1] == 0 above, "
            "image[1:] > 0 below) whose linear value exceeds 127, averaged in each image")


def _sizes(points, encoding, transpose: bool = False) -> dict:
    """02.3: the share of pixels filled and the points kept at each of SIZES."""
    out = {}
    for name, (H, W) in SIZES.items():
        rows, cols = (W, H) if transpose else (H, W)
        _, s = enc.panoramic(points, **_view(encoding, height=rows, width=cols),
                             return_stats=True)
        out[name] = (s.coverage, s.kept, s.points - s.outside)
    return out


def _sizes_given(answer) -> dict | str:
    if hasattr(answer, "to_dict") and not isinstance(answer, Mapping):
        try:
            answer = answer.to_dict("index") if hasattr(answer, "columns") else answer.to_dict()
        except (TypeError, ValueError):
            return f"give a dict; got a {type(answer).__name__}"
    if not isinstance(answer, Mapping):
        return ('give a dict {"64x1800": (coverage, kept), "16x256": (coverage, kept)}; got a '
                f"{type(answer).__name__}")
    if sorted(map(str, answer)) != sorted(SIZES):
        return f"the keys are {', '.join(SIZES)}; got {sorted(map(str, answer))}"
    out = {}
    for name in SIZES:
        row = answer[name]
        if isinstance(row, Mapping):
            row = (row.get("coverage"), row.get("kept"))
        try:
            coverage, kept = (float(v) for v in row)
        except (TypeError, ValueError):
            return (f"{name}: give two numbers, (coverage, kept) (or a dict with those keys); "
                    f"got {row!r}")
        out[name] = (coverage, kept)
    return out


def _same_sizes(given: dict, want: dict, scale: float = 1.0) -> bool:
    return all(abs(given[n][0] - scale * want[n][0]) <= scale * COVERAGE_ATOL
               and math.isclose(given[n][1], want[n][1], rel_tol=KEPT_RTOL) for n in SIZES)


def _why_sizes(answer, points, encoding) -> str:
    s = _sizes(points, encoding)
    (c_big, k_big, _), (c_small, k_small, _) = s["64x1800"], s["16x256"]
    fills = "fills more" if c_small > c_big else "fills less"
    return (f"16x256 {fills} of its pixels ({c_small:.0%} against {c_big:.0%}: each pixel spans "
            f"more rays) but keeps {k_small:,} points against {k_big:,}: one point per filled "
            "pixel, the others merged into a nearer point's pixel. Coverage alone does not say "
            "what an encoding keeps.")


def _leaders(answer, points, encoding) -> Choice:
    s = _sizes_given(answer)
    return Choice(max(SIZES, key=lambda n: s[n][0]), max(SIZES, key=lambda n: s[n][1]))


@exercise("02.3", "64x1800 against 16x256: what each loses", why=_why_sizes, predicted=_leaders)
def image_sizes(answer, points, encoding):
    """Right: for 64x1800 and 16x256 (rows x columns, the field of view and range of
    ``encoding``), the share of pixels filled (a fraction, within 0.002) and the points kept
    (one per filled pixel, within 0.5 %): {"64x1800": (coverage, kept), "16x256": (...)}, or a
    DataFrame indexed by size with columns coverage and kept."""
    given = _sizes_given(answer)
    if isinstance(given, str):
        return given
    want = _sizes(points, encoding)
    if _same_sizes(given, want):
        return None
    if _same_sizes(given, want, scale=100.0):
        return "the coverage is a fraction of the pixels (0 to 1), not a percentage"
    swapped = {a: given[b] for a, b in zip(SIZES, reversed(SIZES))}
    if _same_sizes(swapped, want):
        return "the two sizes are swapped: 64x1800 is the paper profile's image, 16x256 quick's"
    if _same_sizes(given, _sizes(points, encoding, transpose=True)):
        return "the sizes are rows x columns: height 64 and width 1800, height 16 and width 256"
    in_view = {n: (want[n][0], want[n][2]) for n in SIZES}
    if all(math.isclose(given[n][1], in_view[n][1], rel_tol=KEPT_RTOL) for n in SIZES):
        return ("those are the points in view; an image keeps one point per filled pixel "
                "(stats.kept), the others are merged away (stats.lost)")
    return ("compare with panoramic(points, height=.., width=.., return_stats=True): its "
            "stats' coverage and kept, at each size")
