"""The curve's design: which drives and pairs a point trains on (nested stretches of the
profile's own training drives, so that its largest point is the profile's own training),
its schedule (the same optimizer steps at every size), its configs, and what identifies its
numbers."""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path

from pco.config.profile import PROJECT_ROOT, Config, for_model, training_identity
from pco.training.splits import Split

#: the model the curve trains
MODEL = "deeppco"
#: the pairs of the paper's training set (KITTI 00-03 and 05-09: 21,729 scans in 9 drives)
PAPER_PAIRS = 21_700
#: the curve's target: DeepPCO's held-out t_rel this far below the mean-motion predictor's
TARGET_GAIN = 0.30
#: the columns of a run's row: t_rel (m, the mean of each drive's own) on the held-out drives
#: of the training styles, "unseen_" on the drives of unseen styles, "tail_" on the stretch
#: after the run's pairs (pooled); "_bias": the mean absolute speed bias over the drives'
#: halves (%, ``pco.evaluation.metrics.forward_bias``)
SCORES = ("deeppco", "translation_subnet", "flownet_subnet", "mean_motion", "deeppco_bias",
          "unseen_deeppco", "unseen_mean_motion", "unseen_bias", "tail_deeppco",
          "tail_mean_motion")


class CurveError(ValueError):
    """A curve that cannot be made or read as asked (drives, sizes, a missing report)."""


def scored_drives(cfg: Config) -> list[str]:
    """The drives of the training styles every run is scored on, whole: ``curve.held_out``,
    else the profile's own held-out drives (``data.val`` and ``data.held_out``, as its
    report scores them)."""
    from pco.studies.held_out import drives

    scored = list(cfg.curve.held_out) or drives(cfg)
    if not scored:
        raise CurveError(f"profile '{cfg.name}': the curve has no drive to be scored on: name "
                         "curve.held_out, or give the profile data.val or data.held_out")
    return scored


def curve_drives(cfg: Config) -> list[str]:
    """The drives the pairs come from: ``curve.train``, else the profile's training drives
    less the scored ones; never a scored, validation or test drive."""
    c, scored = cfg.curve, scored_drives(cfg)
    drives = list(c.train) if c.train else [s for s in cfg.data.train if s not in scored]
    bad = sorted(set(drives) & {*scored, *cfg.unseen, *cfg.data.val, *cfg.data.test})
    if bad or not drives:
        raise CurveError(f"curve drives {drives}: need at least one, none scored "
                         f"({', '.join(scored)}), a validation or a test drive "
                         f"(bad: {', '.join(bad)})")
    return drives


def tail_of(n: int, val_fraction: float) -> int:
    """Validation pairs after ``n`` training pairs: the tail a drive of n + tail pairs has
    under ``train.val_fraction`` (``pco.training.splits.tail_split``), at least one when asked."""
    return max(1, round(n * val_fraction / (1.0 - val_fraction))) if val_fraction > 0 else 0


def per_drive(n: int, drives: int) -> list[int]:
    """``n`` training pairs shared out over the drives, the first ones one more."""
    return [n // drives + (i < n % drives) for i in range(drives)]


def curve_config(cfg: Config) -> Config:
    """The training config of every run: the profile's DeepPCO recipe on the profile's own
    drives and data (the same scans and caches as its reproduction), its epoch picked as the
    profile's runs pick it (``data.val`` whole, else each stretch's tail)."""
    out = copy.deepcopy(for_model(cfg, MODEL))
    out.recipes = {}  # merged into train: fit must not apply it again over the curve's epochs
    out.data.train = curve_drives(cfg)
    out.data.sequences = list(dict.fromkeys([*out.data.train, *cfg.data.val]))
    out.data.test, out.data.held_out, out.data.unseen = [], [], []
    return out


def scoring_config(cfg: Config) -> Config:
    """The profile's own data with the scored drives (``scored_drives``, then the unseen
    styles') as the drives predicted: ``pco.studies.held_out.drives`` of it are the scored."""
    out = copy.deepcopy(cfg)
    scored = scored_drives(cfg)
    out.data.val, out.data.held_out = scored, []
    out.data.sequences = out.data.test = list(dict.fromkeys([*scored, *cfg.unseen]))
    out.data.train = []  # nothing trains from it; only these drives are made if missing
    return out


def split_for(cfg: Config, n: int, lengths: dict[str, int],
              val: dict[str, int] | None = None) -> Split:
    """The pieces of point ``n``: the first pairs of each drive, and what picks its epoch:
    the whole ``val`` drives (``data.val``) when given, else the stretch's tail."""
    f, val = cfg.train.val_fraction, val or {}
    split = Split(val=[(s, 0, m) for s, m in val.items()])
    for (seq, have), m in zip(lengths.items(), per_drive(n, len(lengths))):
        tail = 0 if val else tail_of(m, f)
        if m < 1 or m + tail > have:
            raise CurveError(f"curve point {n}: drive {seq} has {have} pairs, the point needs "
                             f"{m}" + (f" + {tail} (validation tail)" if tail else "")
                             + "; lower curve.pairs")
        split.train.append((seq, 0, m))
        if tail:
            split.val.append((seq, m, m + tail))
    return split


def tails(cfg: Config, split: Split, lengths: dict[str, int]) -> list[tuple[str, int, int]]:
    """The stretch after each drive's pairs, scored and never chosen on (the tail its
    point's drives would hold out under ``train.val_fraction``), where the drive has it: a
    point of every pair has none."""
    if any(s in lengths for s, _, _ in split.val):
        return [p for p in split.val if p[0] in lengths]  # the tails pick the epoch already
    out = []
    for seq, _, m in split.train:
        tail = tail_of(m, cfg.train.val_fraction)
        if tail and m + tail <= lengths[seq]:
            out.append((seq, m, m + tail))
    return out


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
            "held_out": scored_drives(cfg), "unseen": cfg.unseen, "frames": cfg.data.frames,
            "drives": curve_drives(cfg), "val": list(cfg.data.val), "steps": cfg.curve.steps}


def training_part(values: dict) -> dict:
    """The identity's training settings from a config dict, a saved identity's too: settings
    a newer pco added read at their defaults (``training_identity``), so that a curve made
    before them is not taken as stale while they are left at what it was made with."""
    values = json.loads(json.dumps(values))
    halved = (values.get("train") or {}).pop("halved_after", None)  # a saved identity's
    train = training_identity(values)
    train.pop("recipes"), train.pop("name")  # DeepPCO's recipe is merged into train already
    for key in ("synthetic_root", "kitti_root", "sequences", "train", "test", "val",
                "held_out", "unseen"):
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
