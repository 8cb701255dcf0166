"""Where KISS-ICP's initial guess comes from: the guided and the two-guess KISS-ICP.

KISS-ICP guesses each scan's pose from constant velocity. Notebook 07 hands it a learned
guess instead (``guided_kiss_icp``), or registers from both guesses and keeps the
registration that fits the local map better (``two_guess_kiss_icp``); ``pco.evaluation.icp``
runs either over a sequence.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pco.config.studies import FIT_CRITERIA
from pco.geometry import rotation_angle

#: fits closer than this are a tie, and a tie keeps constant velocity's registration: two ICPs
#: that converge to one minimum differ by the rounding of their sums, which must not choose
TIE = 1e-9


class IcpError(ValueError):
    """A scan KISS-ICP cannot register (wrong shape, empty, NaN) or a bad setting."""


def guided_kiss_icp(config):
    """A ``KissICP`` whose next initial guess can come from outside (a learned prior).

    KISS-ICP guesses each scan's pose as ``last_pose @ last_delta``: the last motion
    again (constant velocity). ``register_frame(frame, times, motion)`` first sets
    ``last_delta`` to ``motion``, the relative pose from the last scan to this one that
    another odometry predicts (DeepPCO's, notebook 07), so the guess becomes
    ``last_pose @ motion``; KISS-ICP's own update then runs unchanged (its adaptive
    threshold learns from how far ICP moved from this guess). ``motion=None`` keeps
    the constant-velocity guess.
    """
    from kiss_icp.kiss_icp import KissICP

    class GuidedKissICP(KissICP):
        def register_frame(self, frame, timestamps, motion=None):
            if motion is not None:
                self.last_delta = np.asarray(motion, dtype=np.float64)
            return super().register_frame(frame, timestamps)

    return GuidedKissICP(config)


@dataclass(frozen=True)
class TwoGuess:
    """How the two-guess KISS-ICP (``two_guess_kiss_icp``) keeps one registration per scan.

    ``fit``: how a registration's fit to the local map is scored (``map_fit``: "inliers" or
    "cost"). ``trigger``: the learned guess is registered too when the constant-velocity
    registration moved more than ``trigger`` times the adaptive threshold from its guess
    (``model_error``); 0 registers it on every scan. ``margin``: the learned registration is
    kept when its fit beats constant velocity's by more than this (a share of the points).
    ``floor``: the learned guess is registered only where constant velocity's own fit is below
    it (None: wherever ``trigger`` says); a registration that already fits that well leaves
    the learned one nothing to win, so the second ICP, most of the run's time, is skipped.
    """

    fit: str = "inliers"
    trigger: float = 0.0
    margin: float = 0.0
    floor: float | None = None

    def __post_init__(self):
        if self.fit not in FIT_CRITERIA:
            raise IcpError(f"two_guess.fit {self.fit!r}: expected one of {', '.join(FIT_CRITERIA)}")
        for name in ("trigger", "margin"):
            if not getattr(self, name) >= 0:
                raise IcpError(f"two_guess.{name} {getattr(self, name)}: must be >= 0")
        if self.floor is not None and not np.isfinite(self.floor):
            raise IcpError(f"two_guess.floor {self.floor}: a number, or None for no floor")


def model_error(deviation: np.ndarray, max_range: float) -> float:
    """How far a correction moves a point at ``max_range`` (m): |t| + 2 r sin(theta / 2), the
    measure KISS-ICP's adaptive threshold is built from (its ``ComputeModelError``)."""
    theta = float(rotation_angle(deviation[None])[0])
    return float(np.linalg.norm(deviation[:3, 3]) + 2.0 * max_range * np.sin(theta / 2.0))


def map_fit(points: np.ndarray, pose: np.ndarray, tree, sigma: float, fit: str) -> float:
    """How well ``points`` (a scan's, sensor frame) placed at ``pose`` fit a local map whose
    points ``tree`` (a ``scipy.spatial.cKDTree``) holds; higher is better. With r a point's
    distance to its nearest map point and sigma KISS-ICP's adaptive threshold:

    * "inliers": the share of the points with r <= sigma;
    * "cost": minus the mean r^2 / (sigma + r^2), the Geman-McClure cost KISS-ICP's ICP
      minimises (the weights sigma^2 / (sigma + r^2)^2 of its Eq. 11 solve), a point with
      no map point within ICP's correspondence distance 3 sigma counted at the kernel's 1.
    """
    placed = points @ pose[:3, :3].T + pose[:3, 3]
    r, _ = tree.query(placed, distance_upper_bound=3.0 * sigma)  # inf: none within 3 sigma
    if fit == "inliers":
        return float(np.mean(r <= sigma))
    r2 = np.square(r[np.isfinite(r)])
    return -float((np.sum(r2 / (sigma + r2)) + np.sum(~np.isfinite(r))) / len(r))


def two_guess_kiss_icp(config, two_guess: TwoGuess):
    """A ``KissICP`` that registers a scan from two guesses and keeps the one that fits.

    ``register_frame(frame, times, motion)`` runs KissICP's own steps (preprocess, voxelize,
    the adaptive threshold sigma, its registration ``align_points_to_map``) from the
    constant-velocity guess ``last_pose @ last_delta`` and, where ``two_guess.trigger`` says,
    from the learned guess ``last_pose @ motion`` too; it keeps the learned registration
    only when its ``map_fit`` to the local map beats constant velocity's by more than
    ``two_guess.margin``. KISS-ICP's update (threshold, map, motion, pose) then runs on the
    kept one, so a learned guess that lands in a wrong minimum costs time, not accuracy.
    ``motion=None`` is plain KISS-ICP. ``tried`` and ``kept`` count the scans registered
    from the learned guess too, and those whose learned registration was kept; ``fits``
    holds constant velocity's fit on every scan it was scored on and whether the learned
    registration was kept there (what ``two_guess.floor`` is chosen from).
    """
    from kiss_icp.kiss_icp import KissICP
    from scipy.spatial import cKDTree

    max_range, trigger = config.data.max_range, two_guess.trigger

    class TwoGuessKissICP(KissICP):
        tried = kept = 0

        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            self.fits: list[tuple[float, bool]] = []

        def register_frame(self, frame, timestamps, motion=None):
            frame = self.preprocessor.preprocess(frame, timestamps, self.last_delta)
            source, frame_downsample = self.voxelize(frame)
            self.register(source, frame_downsample, motion)
            return frame, source

        def register(self, source, frame_downsample, motion=None, own=None) -> np.ndarray:
            """The steps after voxelizing; ``own``: this scan's constant-velocity registration
            when another odometry in this one's state made it (``run_kiss_icp(beside=True)``)."""
            # once a scan: computing it takes in the last correction
            sigma = self.adaptive_threshold.get_threshold()
            guess = self.last_pose @ self.last_delta
            pose = own if own is not None else self._align(source, guess, sigma)
            if motion is not None and not self.local_map.empty() and (
                    two_guess.trigger == 0
                    or model_error(np.linalg.inv(guess) @ pose, max_range) > trigger * sigma):
                tree = cKDTree(self.local_map.point_cloud())
                own_fit = map_fit(source, pose, tree, sigma, two_guess.fit)
                keep = False
                if two_guess.floor is None or own_fit < two_guess.floor:
                    self.tried += 1
                    learned_guess = self.last_pose @ motion
                    learned = self._align(source, learned_guess, sigma)
                    keep = (map_fit(source, learned, tree, sigma, two_guess.fit)
                            > own_fit + two_guess.margin + TIE)
                    if keep:
                        self.kept += 1
                        guess, pose = learned_guess, learned
                self.fits.append((round(own_fit, 5), keep))
            # KISS-ICP's update step, on the kept registration
            self.adaptive_threshold.update_model_deviation(np.linalg.inv(guess) @ pose)
            self.local_map.update(frame_downsample, pose)
            self.last_delta = np.linalg.inv(self.last_pose) @ pose
            self.last_pose = pose
            return pose

        def _align(self, source, guess, sigma):
            return self.registration.align_points_to_map(
                points=source, voxel_map=self.local_map, initial_guess=guess,
                max_correspondance_distance=3 * sigma, kernel=sigma)

    return TwoGuessKissICP(config)
