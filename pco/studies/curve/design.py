"""The curve's design: which drives and pairs a point trains on, its schedule (the same
optimizer steps at every size), its configs, and what identifies its numbers."""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path

from pco.config.profile import PROJECT_ROOT, Config, for_model, training_identity, work_root
from pco.training.splits import Split

#: the model the curve trains
MODEL = "deeppco"
#: the pairs of the paper's training set (KITTI 00-03 and 05-09: 21,729 scans in 9 drives)
PAPER_PAIRS = 21_700
#: the curve's target: DeepPCO's held-out t_rel this far below the mean-motion predictor's
TARGET_GAIN = 0.30
#: the columns of a run's row, scored on the held-out drives unless "tail"
SCORES = ("deeppco", "translation_subnet", "flownet_subnet", "mean_motion",
          "tail_deeppco", "tail_mean_motion")


class CurveError(ValueError):
    """A curve that cannot be made or read as asked (drives, sizes, a missing report)."""


def curve_drives(cfg: Config) -> list[str]:
    """The drives the pairs come from: ``curve.train``, else the training drives less the
    held-out ones; never a held-out or test drive."""
    c = cfg.curve
    drives = list(c.train) if c.train else [s for s in cfg.data.train if s not in c.held_out]
    bad = sorted(set(drives) & {*c.held_out, *cfg.data.test})
    if bad or not drives:
        raise CurveError(f"curve drives {drives}: need at least one, none held out "
                         f"({', '.join(c.held_out)}) or a test drive (bad: {', '.join(bad)})")
    return drives


def tail_of(n: int, val_fraction: float) -> int:
    """Validation pairs after ``n`` training pairs: the tail a drive of n + tail pairs has
    under ``train.val_fraction`` (``pco.training.splits.tail_split``), at least one when asked."""
    return max(1, round(n * val_fraction / (1.0 - val_fraction))) if val_fraction > 0 else 0


def per_drive(n: int, drives: int) -> list[int]:
    """``n`` training pairs shared out over the drives, the first ones one more."""
    return [n // drives + (i < n % drives) for i in range(drives)]


def curve_frames(cfg: Config) -> int:
    """Scans per curve drive: its largest point's pairs and their tail, plus one."""
    big = per_drive(max(cfg.curve.pairs), len(curve_drives(cfg)))[0]
    return big + tail_of(big, cfg.train.val_fraction) + 1


def curve_config(cfg: Config) -> Config:
    """The training config of every run: the profile's DeepPCO recipe on the curve drives."""
    out = copy.deepcopy(for_model(cfg, MODEL))
    out.recipes = {}  # merged into train: fit must not apply it again over the curve's epochs
    drives = curve_drives(cfg)
    out.data.train, out.data.sequences, out.data.test = drives, drives, []
    out.data.val = []  # each point holds out its own tail (split_for); 08 and 09 score it
    out.data.held_out = []
    if not cfg.uses_real_kitti:
        out.data.frames = curve_frames(cfg)
        out.data.synthetic_root = str(work_root() / "data" / f"synthetic-{cfg.name}-curve")
    return out


def scoring_config(cfg: Config) -> Config:
    """The profile's own data with the held-out drives as the drives predicted."""
    out = copy.deepcopy(cfg)
    out.data.sequences = out.data.test = list(cfg.curve.held_out)
    out.data.train = []  # nothing trains from it; only these drives are made if missing
    out.data.val = out.data.held_out = []
    return out


def split_for(cfg: Config, n: int, lengths: dict[str, int]) -> Split:
    """The pieces of point ``n``: the first pairs of each drive, then their tail."""
    f = cfg.train.val_fraction
    split = Split()
    for (seq, have), m in zip(lengths.items(), per_drive(n, len(lengths))):
        tail = tail_of(m, f)
        if m < 1 or m + tail > have:
            raise CurveError(f"curve point {n}: drive {seq} has {have} pairs, the point needs "
                             f"{m} + {tail} (validation tail); raise data.frames or lower pairs")
        split.train.append((seq, 0, m))
        if tail:
            split.val.append((seq, m, m + tail))
    return split


def schedule(cfg: Config, n: int) -> tuple[int, int, int]:
    """(epochs, steps per epoch, lr_step) of point ``n``: ``curve.steps`` steps in all, the
    learning rate halved at the profile's fraction of its epochs (``lr_step`` of ``epochs``)."""
    t = for_model(cfg, MODEL).train
    samples = n * (2 if t.reverse_aug else 1) * (2 if t.mirror_aug else 1)
    per_epoch = math.ceil(samples / t.batch_size)
    epochs = max(1, math.ceil(cfg.curve.steps / per_epoch))
    steps = min(per_epoch, math.ceil(cfg.curve.steps / epochs))
    return epochs, steps, max(1, int(epochs * t.lr_step / t.epochs + 0.5))


def identity(cfg: Config) -> dict:
    """What the curve's numbers depend on, without paths: the profile's DeepPCO training,
    the world, the held-out drives and the curve's sizes (a report from other settings is
    stale)."""
    from pco.data.synthetic import VERSION

    return {"training": training_part(curve_config(cfg).to_dict()),
            "world": None if cfg.uses_real_kitti else VERSION,
            "held_out": list(cfg.curve.held_out), "held_out_frames": cfg.data.frames,
            "drives": curve_drives(cfg), "steps": cfg.curve.steps}


def training_part(values: dict) -> dict:
    """The identity's training settings from a config dict, a saved identity's too: settings
    a newer pco added read at their defaults (``training_identity``), so that a curve made
    before them is not taken as stale while they are left at what it was made with."""
    values = json.loads(json.dumps(values))
    halved = (values.get("train") or {}).pop("halved_after", None)  # a saved identity's
    train = training_identity(values)
    train.pop("recipes"), train.pop("name")  # DeepPCO's recipe is merged into train already
    for key in ("synthetic_root", "kitti_root", "sequences", "train", "test", "val"):
        train["data"].pop(key, None)
    for key in ("seed", "seeds", "num_workers"):  # each run sets its seed
        train["train"].pop(key, None)
    # the curve's epochs come from its steps (schedule): of the recipe's, only the share of
    # epochs before the rate is halved reaches its runs
    t = train["train"]
    share = round(t.pop("lr_step") / t.pop("epochs"), 6)
    t["halved_after"] = share if halved is None else halved
    return train


def same_identity(saved: dict, now: dict) -> dict:
    """Which parts of a saved identity differ from ``now`` (its training read as today)."""
    saved = {**saved, "training": training_part(saved.get("training") or {})}
    now = json.loads(json.dumps(now))
    return {key: saved.get(key) == now[key] for key in now}


def run_folder(cfg: Config, n: int, seed: int) -> Path:
    return cfg.runs_dir / f"curve-{cfg.name}" / f"pairs{n}-seed{seed}"


def finished(cfg: Config, n: int, seed: int) -> dict | None:
    """The row of a finished run of this point and seed under the same identity, else None."""
    path = run_folder(cfg, n, seed) / "curve.json"
    if not path.is_file():
        return None
    saved = json.loads(path.read_text())
    same = same_identity(saved.get("identity") or {}, identity(cfg))
    return saved["row"] if all(same.values()) else None


def report_folder(cfg: Config) -> Path:
    folder = Path(cfg.curve.report)
    return folder if folder.is_absolute() else PROJECT_ROOT / folder
