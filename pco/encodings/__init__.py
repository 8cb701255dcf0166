"""Point cloud encodings of Section III: 2-D projections and 3-D inputs.

``encode(name, points, cfg)`` dispatches by name to the encoding of one model
family (``ENCODINGS``); the individual functions take keywords too::

    img = panoramic(points, cfg=cfg.encoding)           # (H, W) uint8/float16, DeepPCO's input
    pts = pointnet_input(points, cfg.encoding.pointnet_points)   # (n, 3) float32
    grid = pointgrid(points, cfg)                       # (3K + 1, X, Y, Z) float32
"""

from __future__ import annotations

import numpy as np

from pco.encodings.common import EncodingError, EncodingStats, check_points
from pco.encodings.panoramic import panoramic, range_image, unproject
from pco.encodings.pointgrid import pointgrid
from pco.encodings.pointnet import farthest_point_sampling, pointnet_input
from pco.encodings.views import front_view, top_view

#: encoding name -> the cfg.encoding fields that decide its output (the cache key)
ENCODINGS = {
    "panoramic": ("height", "width", "fov_up", "fov_down", "max_range", "normalization",
                  "depth_dtype"),
    "pointnet": ("pointnet_points", "pointnet_sampling"),
    "pointgrid": ("grid_size", "grid_points", "grid_extent"),
}


def encode(name: str, points, cfg, seed=0, return_stats=False):
    """Encode one scan with the encoding ``name`` and the sizes of ``cfg`` (or cfg.encoding).

    ``seed`` drives the random sampling of pointnet and pointgrid (panoramic has none).
    """
    if name == "panoramic":
        return panoramic(points, cfg=cfg, return_stats=return_stats)
    if name == "pointnet":
        return pointnet_input(points, cfg=cfg, seed=seed, return_stats=return_stats)
    if name == "pointgrid":
        return pointgrid(points, cfg, seed=seed, return_stats=return_stats)
    raise EncodingError(f"encoding '{name}': unknown (known: {', '.join(ENCODINGS)})")


def output_spec(name: str, cfg) -> tuple[tuple[int, ...], np.dtype]:
    """Shape and dtype of one encoded scan, without encoding anything (to size a cache)."""
    enc = getattr(cfg, "encoding", cfg)
    if name == "panoramic":
        return (enc.height, enc.width), np.dtype(enc.depth_dtype)
    if name == "pointnet":
        return (enc.pointnet_points, 3), np.dtype(np.float32)
    if name == "pointgrid":
        return (3 * enc.grid_points + 1, *enc.grid_size), np.dtype(np.float32)
    raise EncodingError(f"encoding '{name}': unknown (known: {', '.join(ENCODINGS)})")


__all__ = ["ENCODINGS", "EncodingError", "EncodingStats", "check_points", "encode",
           "farthest_point_sampling", "front_view", "output_spec", "panoramic", "pointgrid",
           "pointnet_input", "range_image", "top_view", "unproject"]
