"""The data sections of a profile: which drives (``data:``) and the simulated sensor
(``sensor:``). ``pco.config.profile.Config`` holds one of each; nothing here imports the
rest of pco.
"""

from __future__ import annotations

from dataclasses import dataclass, field


#: sequence ids from here on are drive styles drawn at random (pco.data.styles), not the fixed
#: style of a KITTI namesake (id % 11)
FIRST_DRAWN = 30


def kitti_ids(sequences: list[str]) -> list[str]:
    """Those of ``sequences`` real KITTI has ground truth for (00-10)."""
    return [s for s in sequences if not (s.isdigit() and int(s) > 10)]


@dataclass
class DataConfig:
    sequences: list[str] = field(default_factory=lambda: [f"{i:02d}" for i in range(11)])
    train: list[str] = field(
        default_factory=lambda: ["00", "01", "02", "03", "05", "06", "07", "08", "09"]
    )  # the paper's split (Section V-A)
    test: list[str] = field(default_factory=lambda: ["04", "10"])
    # training drives held out whole to choose on (splits.validation_split); []: the tails
    val: list[str] = field(default_factory=list)
    # more whole drives, never trained on nor chosen on, scored beside data.val in the report;
    # generated with the rest, in the synthetic world only (KITTI has no poses past 10)
    held_out: list[str] = field(default_factory=list)
    # whole drives of styles no training drive has (ids from pco.data.styles.FIRST_DRAWN on,
    # each a draw of pco.data.styles), never trained on nor chosen on: they show whether a
    # model measures the motion or reads the speed off the look of a street it knows
    unseen: list[str] = field(default_factory=list)
    # [low, high] m/frame: the training drives' cruise speeds drawn from this band, not from
    # their style's, so that the look of a street does not tell its speed ([]: the style's)
    train_speeds: list[float] = field(default_factory=list)
    # keep only the encoded caches of the drives whose scans KISS-ICP and the notebooks never
    # read (pco.data.pruned): a reproduction removes those scans once everything is written
    cache_only: bool = False
    frames: int = 200  # frames per synthetic sequence (real KITTI: all of them)
    kitti_root: str | None = None  # real KITTI (PCO_KITTI_ROOT); None -> synthetic
    synthetic_root: str | None = None  # None -> <project>/data/synthetic-<profile>
    seed: int = 0  # the synthetic world's seed


@dataclass
class SensorConfig:
    """The simulated HDL-64E S2 and its errors (``pco.data.lidar``; sources in its docstring).

    Velodyne's data sheet gives the geometry, the range accuracy (< 2 cm, 1 sigma) and the
    reach (50 m on 10 %-reflective pavement, 120 m on cars and foliage); the per-laser
    residuals are what a factory calibration (one vertical, rotational and distance
    correction per laser, the manual's db.xml) leaves behind.
    """

    beams: int = 64
    fov_up: float = 2.0  # deg, the top beam
    fov_down: float = -24.9  # deg, the bottom beam
    azimuth_steps: int = 2048  # rays per beam per sweep
    max_range: float = 120.0  # m
    range_noise: float = 0.02  # m, 1 sigma per return (data sheet: < 2 cm)
    dropout: float = 0.05  # fraction of returns lost at random
    rate_hz: float = 10.0  # sweeps per second
    motion_distortion: bool = False  # rolling-shutter-like sweep during motion
    # per-laser calibration residuals of one unit (fixed for every drive: KITTI had one car)
    elevation_error: float = 0.05  # deg, 1 sigma, each laser's true minus believed elevation
    azimuth_error: float = 0.05  # deg, 1 sigma, each laser's rotational residual
    range_bias: float = 0.02  # m, 1 sigma, each laser's distance-correction residual
    unit_seed: int = 64  # which unit: draws the residuals above
    # returns lost when too little light comes back: a surface of reflectance rho seen at
    # incidence cos returns up to detection_range * sqrt(rho (0.25 + 0.75 cos) / 0.1)
    detection_range: float = 50.0  # m, for 10 % reflectance head-on (data sheet: pavement)
    # a beam that straddles a depth edge returns a range between the two surfaces
    mixed_pixels: float = 0.5  # chance that the farther side of an edge returns mixed
    edge_jump: float = 0.5  # m, the depth step counted as an edge
