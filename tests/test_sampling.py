"""Speed-balanced sampling (pco.training.sampling): the weights flatten the steps' density,
the steps are read through the training set's wrappers, the draws depend on (seed, epoch)
alone, and a training with it runs on tiny."""

import numpy as np
import pytest
import torch
from torch.utils.data import Subset

from pco.config.profile import ConfigError, load_config
from pco.training.augment import Mirrored
from pco.training.sampling import (SamplingError, SpeedBalancedSampler, pair_steps,
                                   speed_weights)


def test_inverse_density_gives_each_speed_band_the_same_share():
    rng = np.random.default_rng(0)
    slow, fast = rng.normal(0.8, 0.02, 3000), rng.normal(2.0, 0.02, 1000)  # 3 to 1
    steps = np.r_[slow, fast]
    alike = speed_weights(steps, 0.0)
    assert np.allclose(alike, 1 / len(steps))  # power 0: every pair as often as without
    flat = speed_weights(steps, 1.0)
    assert flat.sum() == pytest.approx(1.0)
    assert flat[:3000].sum() == pytest.approx(0.5, abs=0.02)  # each band half the draws
    half = speed_weights(steps, 0.5)  # sqrt(3) to 1: between the two
    assert half[:3000].sum() == pytest.approx(3 ** 0.5 / (1 + 3 ** 0.5), abs=0.02)
    assert flat[3000] > flat[0]  # a rare speed weighs more than a common one


class _Pairs:
    """Stands in for a PairDataset: 4 forward items, reversed at 4 + i."""

    reverse_aug = True

    def __len__(self):
        return 8

    def distances(self, items):
        return np.array([0.5, 1.0, 1.5, 2.0])[np.asarray(items)]


def test_the_steps_are_read_through_reversal_and_mirroring():
    subset = Subset(_Pairs(), [0, 2, 4, 6, 7])  # 4, 6 and 7: items 0, 2, 3 reversed
    assert pair_steps(subset).tolist() == [0.5, 1.5, 0.5, 1.5, 2.0]
    mirrored = Mirrored(subset, "panoramic")
    assert pair_steps(mirrored).tolist() == [0.5, 1.5, 0.5, 1.5, 2.0] * 2
    with pytest.raises(SamplingError, match="cannot read the steps of a list"):
        pair_steps([1, 2])


def test_the_draws_follow_the_weights_and_depend_on_seed_and_epoch_alone():
    only = SpeedBalancedSampler(np.array([0.0, 0.0, 1.0, 0.0]))
    assert list(only) == [2, 2, 2, 2] and len(only) == 4
    weights = np.full(1000, 1e-3)
    a, b = SpeedBalancedSampler(weights, seed=3), SpeedBalancedSampler(weights, seed=3)
    assert list(a) == list(b)  # the same seed and epoch: the same draws
    first = list(a)
    a.set_epoch(1)
    assert list(a) != first  # a new epoch, new draws
    shards = [SpeedBalancedSampler(weights, seed=3, num_replicas=3, rank=r) for r in range(3)]
    assert [len(s) for s in shards] == [334] * 3  # 1000 rounded up to a multiple of 3
    together = np.empty(1002, dtype=int)
    for r, s in enumerate(shards):
        together[r::3] = list(s)
    g = torch.Generator().manual_seed(3 * 100_003)
    assert together.tolist() == torch.multinomial(torch.as_tensor(weights), 1002, True,
                                                  generator=g).tolist()


def test_a_training_with_speed_balance_runs_and_the_setting_is_checked(tiny_root, tmp_path):
    from pco.training.train import fit

    cfg = load_config("tiny", {"train.epochs": 1, "train.speed_balance": 1.0})
    run = fit(cfg, "deeppco", run_dir=tmp_path / "run", max_steps=2, progress=False,
              verbose=False)
    assert np.isfinite(run.history[-1]["train_loss"])
    with pytest.raises(ConfigError, match=r"train.speed_balance must be in \[0, 1\]"):
        load_config("tiny", {"train.speed_balance": 1.5})
