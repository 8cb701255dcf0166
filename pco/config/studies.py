"""The settings of the studies beyond the paper's tables (notebooks 07, 08, 09).

Sections of a profile like the others (``prior:``, ``robustness:``, ``curve:``);
``pco.config.profile.Config`` holds one of each. Nothing here imports the rest of pco.
"""

from __future__ import annotations

from dataclasses import dataclass, field

#: how the two-guess KISS-ICP scores a registration against its local map (guesses.map_fit)
FIT_CRITERIA = ("inliers", "cost")


@dataclass
class PriorConfig:
    """Notebook 07: DeepPCO's pose as KISS-ICP's initial guess, where constant velocity errs."""

    sequences: list[str] = field(default_factory=lambda: ["10"])  # drives of the skip sweep
    skips: list[int] = field(default_factory=lambda: [1, 2, 3, 4, 5])  # every k-th scan kept
    scenarios: list[str] = field(default_factory=lambda: ["braking", "turns", "featureless"])
    scenario_sequence: str = "10"  # each scenario changes this drive (pco.data.synthetic)
    scenario_frames: int = 200
    max_t_m: float = 0.5  # a frame whose relative pose errs more is a registration failure
    max_r_deg: float = 2.0
    # the two-guess KISS-ICP (pco.evaluation.guesses.TwoGuess): DeepPCO's guess registered beside
    # constant velocity's when that one's correction exceeds trigger x the adaptive threshold
    # (0: on every scan), kept when its fit (FIT_CRITERIA) beats constant velocity's by margin
    # chosen on 08's and 09's scenario drives, the only setting tried that fails on no drive more
    # than constant velocity (docs/results/quick-choices/two-guess-prior.md)
    fit: str = "inliers"
    trigger: float = 0.0
    margin: float = 0.02
    # DeepPCO's guess is registered only where constant velocity's fit is below floor: on 08
    # and 09 no learned registration was kept where that fit was 0.94 or more
    # (docs/results/quick-choices/two-guess-prior.md), so 0.95 changes no choice made there
    floor: float | None = 0.95


@dataclass
class RobustnessConfig:
    """Notebook 08: each method on corrupted test drives, one curve per corruption."""

    sequences: list[str] = field(default_factory=lambda: ["04", "10"])
    icp_frames: int = 0  # KISS-ICP on the first this many scans of each (0: all of them)
    noise: list[float] = field(default_factory=lambda: [0.02, 0.05, 0.1, 0.2, 0.3])  # m
    dropout: list[float] = field(default_factory=lambda: [0.3, 0.6, 0.8, 0.9])
    beams: list[int] = field(default_factory=lambda: [32, 16])
    fog: list[float] = field(default_factory=lambda: [80.0, 50.0, 30.0])  # m
    motion: list[int] = field(default_factory=lambda: [1])


@dataclass
class CurveConfig:
    """Notebook 09 (``pco curve``): DeepPCO on growing numbers of distinct training pairs,
    scored on whole training drives held out from every run (never a test drive)."""

    # scored on, whole ([]: the profile's own held-out drives, data.val and data.held_out)
    held_out: list[str] = field(default_factory=list)
    train: list[str] = field(default_factory=list)  # the pairs' drives ([]: data.train - held_out)
    pairs: list[int] = field(default_factory=lambda: [200, 400, 800, 1600, 3200])
    seeds: list[int] = field(default_factory=lambda: [0, 1])
    steps: int = 1600  # optimizer steps of every run: the same compute at every size
    report: str = "docs/results/curve"  # where `pco curve` writes (relative: the project's)
    notebook_trains: bool = False  # notebook 09 trains a missing curve (tiny), else reads it
