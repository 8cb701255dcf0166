"""Which training pairs an epoch draws: every pair once (the default, ``DistributedSampler``),
or pairs drawn by how rare their speed is (``train.speed_balance``).

A network that cannot tell a speed from the scans falls back on the training speeds' mean: an
L2 loss is least, under doubt, at the mean. The synthetic world's styles drive at a few narrow
speed bands, so some speeds are common and others rare, and DeepPCO's forward step is biased
toward the common ones (docs/recipe.md, "Taking the street out of the speed"). Drawing each
pair with a weight of the density of its step among the training pairs to the power
``-speed_balance`` (1: every speed about as often; 0.5: the square root of the inverse, the
milder reweighting of Yang et al., "Delving into Deep Imbalanced Regression", ICML 2021, whose
label-distribution smoothing the Gaussian density below is) flattens the speeds a network sees.
"""

from __future__ import annotations

import numpy as np
import torch
from torch.utils.data import Dataset, Sampler, Subset

#: m per frame: the width of the Gaussian that smooths the steps' density (about a tenth of
#: quick's training speeds' spread, wide enough that a speed met once is not drawn alone)
BANDWIDTH = 0.1


class SamplingError(ValueError):
    """A training set whose pairs' steps cannot be read (a wrapper this module does not know)."""


def pair_steps(dataset: Dataset) -> np.ndarray:
    """How far (m) the car moves within each training sample of ``dataset``: a ``Subset`` of a
    ``PairDataset`` (reversed items move as far), or that ``Mirrored`` (the same steps twice)."""
    from pco.training.augment import Mirrored

    if isinstance(dataset, Mirrored):
        return np.tile(pair_steps(dataset.dataset), 2)
    if isinstance(dataset, Subset) and hasattr(dataset.dataset, "distances"):
        pairs = dataset.dataset
        forward = len(pairs) // 2 if pairs.reverse_aug else len(pairs)
        return pairs.distances(np.asarray(dataset.indices) % forward)
    raise SamplingError(f"train.speed_balance: cannot read the steps of a {type(dataset).__name__}"
                        " (a pair model's pairs, mirrored or not)")


def speed_weights(steps: np.ndarray, power: float, bandwidth: float = BANDWIDTH) -> np.ndarray:
    """Each sample's weight, the Gaussian-smoothed density of its step to the power ``-power``,
    normalized to sum to one (power 0: every sample alike)."""
    steps = np.asarray(steps, dtype=np.float64)
    grid = np.arange(steps.min() - 3 * bandwidth, steps.max() + 3 * bandwidth, bandwidth / 4)
    counts, _ = np.histogram(steps, bins=np.r_[grid, grid[-1] + bandwidth / 4])
    kernel = np.exp(-0.5 * (np.arange(-12, 13) / 4.0) ** 2)  # +-3 bandwidths, 4 bins each
    density = np.convolve(counts, kernel / kernel.sum(), mode="same")
    at = np.clip(np.searchsorted(grid, steps, side="right") - 1, 0, len(grid) - 1)
    weights = density[at] ** -float(power)
    return weights / weights.sum()


class SpeedBalancedSampler(Sampler):
    """``len(weights)`` draws with replacement by ``weights`` each epoch, from ``(seed, epoch)``
    alone, every process taking its share (as ``DistributedSampler`` shards the pairs)."""

    def __init__(self, weights: np.ndarray, seed: int = 0, num_replicas: int = 1, rank: int = 0):
        self.weights = torch.as_tensor(weights, dtype=torch.float64)
        self.seed, self.num_replicas, self.rank, self.epoch = seed, num_replicas, rank, 0
        self.total = -(-len(self.weights) // num_replicas) * num_replicas

    def set_epoch(self, epoch: int) -> None:
        self.epoch = epoch

    def __len__(self) -> int:
        return self.total // self.num_replicas

    def __iter__(self):
        g = torch.Generator().manual_seed(self.seed * 100_003 + self.epoch)
        draws = torch.multinomial(self.weights, self.total, replacement=True, generator=g)
        return iter(draws[self.rank::self.num_replicas].tolist())
