"""The panoramic depth image of DeepPCO (Section III-A, Eqs. (1)-(4)).

Each point (x, y, z) in the Velodyne frame (x forward, y left, z up) maps to

    theta = atan2(y, x)                      (1)  azimuth
    phi   = arcsin(z / sqrt(x^2+y^2+z^2))    (2)  elevation
    col   = floor((pi - theta) / dtheta)     (3)  dtheta = 2 pi / width
    row   = floor((fov_up - phi) / dphi)     (4)  dphi = (fov_up - fov_down) / height

Conventions fixed here (the paper leaves them open):
- column 0 starts at azimuth +180 deg (straight behind) and columns run clockwise
  seen from above, so straight ahead is column width/2, the left side (+y) lies
  left of it and the right side right of it, as a panorama seen from the sensor;
- row 0 is the top of the field of view (``fov_up``). Points within half a row of
  the field of view land in the edge row (the HDL-64E's bottom beam sits exactly
  at ``fov_down``); points farther outside are dropped (``stats.outside``);
- several points in one pixel: the nearest wins;
- depth: ``common.quantize_depth`` (inverse: near -> 255, ``max_range`` and beyond
  -> 1, empty pixel 0), rounded to uint8 or kept unrounded in float16
  (``depth_dtype``). Ranges beyond ``max_range`` are clipped, not dropped.

``unproject`` is the inverse: a pixel centre and its depth back to a point,
exact to within half a pixel in angle and one depth step (max_range / 255; float16: a
fraction of it).
"""

from __future__ import annotations

import numpy as np

from pco.encodings.common import (DEPTH_DTYPES, EncodingError, EncodingStats, check_points,
                                  dequantize_depth, is_config, positive_int, quantize_depth,
                                  resolve, scatter_nearest, split_xyz)

DEFAULTS = dict(height=64, width=1800, fov_up=2.0, fov_down=-24.9, max_range=120.0,
                normalization="inverse", depth_dtype="uint8")


def _params(cfg, height, width, fov_up, fov_down, max_range, normalization, where,
            depth_dtype="uint8"):
    if is_config(height):  # panoramic(points, cfg.encoding) positionally
        cfg, height = height, DEFAULTS["height"]
    given = dict(height=height, width=width, fov_up=fov_up, fov_down=fov_down,
                 max_range=max_range, normalization=normalization, depth_dtype=depth_dtype)
    p = resolve(cfg, DEFAULTS, given, where)
    p["height"] = positive_int(p["height"], f"{where}: height")
    p["width"] = positive_int(p["width"], f"{where}: width")
    if not float(p["fov_up"]) > float(p["fov_down"]):
        raise EncodingError(f"{where}: fov_up ({p['fov_up']}) must be above fov_down ({p['fov_down']})")
    if not float(p["max_range"]) > 0:
        raise EncodingError(f"{where}: max_range must be positive, got {p['max_range']!r}")
    if p["normalization"] not in ("inverse", "linear"):
        raise EncodingError(f"{where}: normalization must be 'inverse' or 'linear', "
                            f"got {p['normalization']!r}")
    if p["depth_dtype"] not in DEPTH_DTYPES:
        raise EncodingError(f"{where}: depth_dtype must be one of {', '.join(DEPTH_DTYPES)}, "
                            f"got {p['depth_dtype']!r}")
    return p


def _pixels(points, p):
    """Eqs. (1)-(4): flat pixel index, range and in-view mask of every valid point."""
    xyz, r, invalid = split_xyz(check_points(points))
    H, W = p["height"], p["width"]
    up, down = np.deg2rad(p["fov_up"]), np.deg2rad(p["fov_down"])
    theta = np.arctan2(xyz[1], xyz[0])  # (1)
    phi = np.divide(xyz[2], r)
    np.arcsin(phi, out=phi)  # (2)
    theta = np.float32(np.pi) - theta
    theta *= np.float32(W / (2.0 * np.pi))
    col = theta.astype(np.int32)  # (3); theta - pi >= 0, so truncation is floor
    col[col >= W] -= W  # azimuth -180 deg is +180 deg: column 0
    rowf = np.float32(up) - phi
    rowf *= np.float32(H / (up - down))  # (4), fractional row
    inside = np.abs(rowf - np.float32(H / 2.0)) < np.float32(H / 2.0 + 0.5)
    row = rowf.astype(np.int32)  # truncation is floor on [0, H); edges clipped next
    np.clip(row, 0, H - 1, out=row)
    row *= W
    row += col
    return row, r, inside, invalid, len(points)


def panoramic(points, height=64, width=1800, fov_up=2.0, fov_down=-24.9, max_range=120.0,
              normalization="inverse", depth_dtype="uint8", *, cfg=None, return_stats=False):
    """(N, 3+) points -> (height, width) panoramic depth image (Eqs. (1)-(4)), depth values
    in [1, 255] (0: no return) stored as ``depth_dtype``: uint8 rounds them, float16 not.

    ``cfg`` (a ``Config`` or ``EncodingConfig``, also accepted in place of ``height``)
    supplies every parameter at once. With ``return_stats=True`` returns
    ``(image, EncodingStats)``. NaN/inf points are dropped and counted; an empty
    scan gives an all-zero image.
    """
    p = _params(cfg, height, width, fov_up, fov_down, max_range, normalization, "panoramic",
                depth_dtype)
    flat, r, inside, invalid, n = _pixels(points, p)
    value = quantize_depth(r, p["max_range"], p["normalization"], p["depth_dtype"])
    value *= inside  # out-of-view points become 0, which never wins a pixel
    img = scatter_nearest(flat, value, p["height"] * p["width"], p["normalization"])
    img = img.reshape(p["height"], p["width"])
    if not return_stats:
        return img
    filled = int(np.count_nonzero(img))
    in_view = int(np.count_nonzero(inside))
    stats = EncodingStats(points=n, invalid=invalid, outside=len(r) - in_view, kept=filled,
                          lost=in_view - filled,
                          clipped=int(np.count_nonzero(r[inside] > p["max_range"])),
                          cells=img.size, empty=img.size - filled)
    return img, stats


def range_image(points, height=64, width=1800, fov_up=2.0, fov_down=-24.9, max_range=120.0,
                *, cfg=None):
    """The float variant: (height, width) float32 range in metres, nearest wins, empty 0.

    No quantization and no clipping: the exact range of the nearest point.
    """
    p = _params(cfg, height, width, fov_up, fov_down, max_range, "inverse", "range_image")
    flat, r, inside, _, _ = _pixels(points, p)
    img = np.full(p["height"] * p["width"], np.inf, dtype=np.float32)
    np.minimum.at(img, flat[inside], r[inside])
    img[np.isinf(img)] = 0.0
    return img.reshape(p["height"], p["width"])


def unproject(image, cfg=None, *, height=None, width=None, fov_up=2.0, fov_down=-24.9,
              max_range=120.0, normalization="inverse"):
    """Panoramic image -> (M, 3) float32 points, one per non-empty pixel, at the pixel centre.

    A uint8 or float16 image (``panoramic``) is read with the depth normalization; a
    float32 image (``range_image``) holds metres. Height and width come from the image.
    """
    image = np.asarray(image)
    if image.ndim != 2:
        raise EncodingError(f"unproject: expected an (H, W) image, got shape {image.shape}")
    H, W = image.shape
    p = _params(cfg, DEFAULTS["height"] if cfg is not None else H,
                DEFAULTS["width"] if cfg is not None else W,
                fov_up, fov_down, max_range, normalization, "unproject")
    if cfg is not None and (p["height"], p["width"]) != (H, W):
        raise EncodingError(f"unproject: image is {H}x{W} but the config says "
                            f"{p['height']}x{p['width']}")
    rows, cols = np.nonzero(image)
    if image.dtype in (np.uint8, np.float16):
        r = dequantize_depth(image[rows, cols], p["max_range"], p["normalization"])
    else:
        r = image[rows, cols].astype(np.float32)
    up, down = np.deg2rad(p["fov_up"]), np.deg2rad(p["fov_down"])
    theta = np.pi - (cols + 0.5) * (2.0 * np.pi / W)  # inverse of (3), pixel centre
    phi = up - (rows + 0.5) * ((up - down) / H)  # inverse of (4)
    xy = r * np.cos(phi)
    return np.stack([xy * np.cos(theta), xy * np.sin(theta), r * np.sin(phi)], 1).astype(np.float32)
