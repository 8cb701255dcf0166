"""From a model name and a split to the training and validation datasets.

The model decides the encoding (``pco.models.ENCODING``) and, for DeepVO, the
window of T consecutive pairs it is trained on. ``prepare_data`` makes sure the
dataset and the encoded cache exist *before* training starts: generating or
encoding in the same process as training slowed a prototype ~15x on two cores.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from torch.utils.data import Dataset, Subset

from pco.config.profile import Config, for_model
from pco.training.runs import TrainError
from pco.training.splits import Split, SplitError, skip_starts, validation_split

SEQUENCE_MODELS = ("deepvo",)  # trained on windows of consecutive pairs


def window_for(model_name: str, cfg: Config, window: int | None = None) -> int:
    """T pairs per sample: 1 for pair models; DeepVO ``window``, train.window or the default."""
    if model_name not in SEQUENCE_MODELS:
        return 1
    from pco.models import DEEPVO_WINDOW

    return int(window or getattr(cfg.train, "window", None) or DEEPVO_WINDOW)


def encoding_of(model_name: str) -> str:
    from pco.models import ENCODING, ModelError, names

    if model_name not in ENCODING:
        raise ModelError(f"model '{model_name}' unknown (known: {', '.join(names())})")
    return ENCODING[model_name]


def prepare_data(cfg: Config, model_name: str, sequences: list[str],
                 progress: bool | None = None, validation: list[str] = ()) -> None:
    """The KITTI-layout dataset (synthetic generated if missing) and its encoded cache.

    ``sequences`` are trained on (with their corrupted versions under
    ``train.corruption_aug``); ``validation``, whole held-out drives, only clean.
    ``progress``: bars while simulating and encoding (default: on a terminal or in Jupyter).
    """
    from pco.data import ensure_dataset
    from pco.training.dataset import build_cache

    ensure_dataset(cfg, progress=progress)
    build_cache(cfg, encoding_of(model_name), [*sequences, *validation], progress=progress)
    for corruption in corruptions_of(cfg):  # the corrupted versions the training mixes in
        build_cache(cfg, encoding_of(model_name), sequences, progress=progress,
                    corruption=corruption)


def _pairs(cfg: Config, model_name: str, sequences: list[str], window: int,
           reverse_aug: bool = False, corruption=None, skips=(1,)):
    from pco.training.dataset import PairDataset

    # the Config (not the folder) as cache: exactly its encoding parameters and data
    return PairDataset(cfg, list(dict.fromkeys(sequences)), encoding_of(model_name),
                       skip=list(skips), reverse_aug=reverse_aug, window=window,
                       corruption=corruption)


def corrupted_training_caches(cfg: Config, models) -> list[tuple]:
    """(encoding, sequence, corruption) of every training drive that a model of ``models``
    mixes in corrupted (its recipe's ``train.corruption_aug``): what the reproduction's
    caches step encodes and its first screen counts."""
    return [(encoding_of(model), seq, c) for model in dict.fromkeys(models)
            for c in corruptions_of(for_model(cfg, model)) for seq in cfg.data.train]


def corruptions_of(cfg: Config) -> list:
    """The ``pco.data.corruptions.Corruption`` of each ``train.corruption_aug`` entry."""
    from pco.data.corruptions import parse

    return [parse(c) for c in cfg.train.corruption_aug]


def sample_counts(cfg: Config, model_name: str, sequences: list[str], window: int) -> dict:
    """Samples per sequence (not augmented): the index space of the splits."""
    pairs = _pairs(cfg, model_name, sequences, window)
    return {s: len(pairs.indices(s)) for s in sequences}


def _subset(cfg, model_name, pieces, window, reverse_aug, corruption=None,
            skips=(1,)) -> Dataset | None:
    """One PairDataset over the pieces' sequences, narrowed to the pieces' items
    (non-overlapping windows for a sequence model); with several ``skips``, the pairs
    (i, i + k) whose both scans lie inside a piece, for each k.

    A single dataset (not one per sequence) keeps PairDataset's vectorized batch gather:
    ``Subset.__getitems__`` hands the whole batch of indices to it at once."""
    if not pieces:
        return None
    pairs = _pairs(cfg, model_name, [p[0] for p in pieces], window, reverse_aug, corruption,
                   skips)
    n = len(pairs) // 2 if reverse_aug else len(pairs)
    fastest = _fastest(pairs, pieces, window, skips) if cfg.train.skips_in_range else None
    index = []
    for seq, a, b in pieces:
        for k in skips:
            # windows of T pairs start every T-th pair: each pair once per epoch, as for the
            # pair models (every start would cost T times the FlowNetS passes per epoch)
            starts, items = skip_starts(a, b, window, k), pairs.indices(seq, k)
            if len(starts) and starts[-1] >= len(items):  # a slice would cut it short unsaid
                raise SplitError(f"split piece {seq} [{a}, {b}): sequence {seq} has "
                                 f"{len(items)} samples at frame skip {k}, not {starts[-1] + 1}")
            forward = items[starts.start:starts.stop:window]
            if fastest is not None and k != skips[0]:  # fill in speeds, add none faster
                forward = forward[pairs.distances(forward) <= fastest]
            index += forward.tolist()
            if reverse_aug:  # PairDataset(reverse_aug=True) holds item i reversed at n + i
                index += (forward + n).tolist()
    return Subset(pairs, index)


def _fastest(pairs, pieces, window, skips) -> float:
    """The longest step (m) of the pieces' pairs at the first skip: ``train.skips_in_range``
    keeps a longer skip's pair only up to it, so frame skips fill in the speeds between the
    training drives' (e.g. a slow street at twice its speed) without adding faster ones; a
    window model's sample is judged by its first pair."""
    items = [pairs.indices(seq, skips[0])[skip_starts(a, b, window, skips[0])]
             for seq, a, b in pieces]
    return float(pairs.distances(np.concatenate(items)).max())


def make_datasets(cfg: Config, model_name: str, split: Split, window: int,
                  reverse_aug: bool, mirror_aug: bool = False) -> tuple[Dataset, Dataset | None]:
    """Training pieces (reversed and mirrored too, if asked; a fraction from corrupted scans
    under ``train.corruption_aug``) and validation pieces (clean, as they are)."""
    from pco.training.augment import CorruptionMix, Mirrored, ScaledWorld, YawRotated

    skips = cfg.train.skips
    train = _subset(cfg, model_name, split.train, window, reverse_aug, skips=skips)
    if cfg.train.corruption_aug and train is not None:
        versions = [_subset(cfg, model_name, split.train, window, reverse_aug, c, skips)
                    for c in corruptions_of(cfg)]
        train = CorruptionMix(train, versions, cfg.train.corruption_fraction, cfg.train.seed)
    if mirror_aug and train is not None:
        train = Mirrored(train, encoding_of(model_name), cfg.encoding.grid_extent)
    if cfg.train.yaw_aug and train is not None:
        train = YawRotated(train, encoding_of(model_name), cfg.train.yaw_aug, cfg.train.seed)
    if cfg.train.scale_aug and train is not None:
        train = ScaledWorld(train, encoding_of(model_name), cfg.encoding.normalization,
                            cfg.train.scale_aug, cfg.train.seed)
    return train, _subset(cfg, model_name, split.val, window, False)


@dataclass
class TrainingSets:
    """What one training reads: its window, split and datasets (``training_sets``)."""

    sequences: list[str]
    window: int  # T pairs per sample (1 but for DeepVO)
    split: Split
    train: Dataset
    val: Dataset | None
    input_shape: tuple  # of one sample, as the model is built for


def training_sets(cfg: Config, model_name: str, sequences: list[str],
                  split: Split | None = None, window: int | None = None) -> TrainingSets:
    """The training and validation datasets of ``model_name`` on ``sequences`` (prepared
    first, ``prepare_data``): ``split`` by default the whole drives ``data.val`` held out,
    else the tail of each sequence (``train.val_fraction``); refused when it validates on a
    test drive."""
    t = cfg.train
    window = window_for(model_name, cfg, window)
    if split is None:
        held_out = sample_counts(cfg, model_name, cfg.data.val, window) if cfg.data.val else None
        split = validation_split(sample_counts(cfg, model_name, sequences, window),
                                 t.val_fraction, held_out)
    leaks = sorted({p[0] for p in split.val} & set(cfg.data.test))
    if leaks:
        raise TrainError(f"validation on test sequence(s) {', '.join(leaks)} would pick the "
                         "epoch on the test set (data.test)")
    train_ds, val_ds = make_datasets(cfg, model_name, split, window, t.reverse_aug,
                                     t.mirror_aug)
    return TrainingSets(sequences, window, split, train_ds, val_ds,
                        tuple(train_ds[0][0].shape))
