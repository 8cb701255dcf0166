"""Configuration: dataclasses with one-line reasons, and the profile presets.

A profile (``pco/config/profiles/<name>.yaml``) only overrides sizes, counts and named
options; every profile runs exactly the same code (nanoGPT's ``config/`` idea). The
training defaults below are the settings Section V-B states (its "50 % weight decay every
10 epochs" read as the rate halved every 10 epochs), and the ``paper`` profile changes no
training setting. The encoding's defaults (64 x 1800, +2.0 to -24.9 deg, 0-120 m, uint8
depth) and the networks' layers are the suite's choices where the paper is silent
(docs/paper-profile.md). The suite's own additions (augmentations, the validation tail and
its best epoch, input standardisation, dropout 0.2, a width multiplier, per-model recipes)
are options that ``quick`` and ``tiny`` switch on.

    cfg = load_config("tiny", {"train.epochs": 3})
    two_stream_cfg = for_model(cfg, "two_stream")     # the profile's recipe for that model
"""

from __future__ import annotations

import copy
import dataclasses
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from pco.config.data import FIRST_DRAWN, DataConfig, SensorConfig, kitti_ids
from pco.config.studies import FIT_CRITERIA, CurveConfig, PriorConfig, RobustnessConfig
from pco.encodings.common import DEPTH_DTYPES

PROFILES_DIR = Path(__file__).parent / "profiles"
PROFILES = ("tiny", "quick", "paper")
DEFAULT_PROFILE = "quick"
TRANSLATIONS = ("strided", "flownets", "flownets_strided")  # models.deeppco.TRANSLATION_DESIGNS
#: the repository root when pco is used from a checkout (where data/, runs/, results/ go)
PROJECT_ROOT = Path(__file__).resolve().parents[2]


def work_root() -> Path:
    """Where data/, cache/, runs/ and results/ go: ``PCO_HOME``, else the project root."""
    return Path(os.environ.get("PCO_HOME") or PROJECT_ROOT)


def relative_path(path) -> str:
    """A path under ``PCO_HOME`` or the project as ``data/...``; others as they are."""
    for root in (work_root(), PROJECT_ROOT):
        try:
            return str(Path(path).resolve().relative_to(Path(root).resolve()))
        except ValueError:
            continue
    return str(path)


class ConfigError(ValueError):
    """A profile file, an override or an environment variable holds a bad value."""


@dataclass
class EncodingConfig:
    height: int = 64  # panoramic rows
    width: int = 1800  # panoramic columns
    fov_up: float = 2.0  # deg
    fov_down: float = -24.9  # deg
    max_range: float = 120.0  # m, farther points clipped
    normalization: str = "inverse"  # near -> 255 (the paper's choice, Section III-A)
    depth_dtype: str = "uint8"  # 255 integer levels; float16: the same scale, unrounded
    pointnet_points: int = 4096  # n of the n x 3 PointNet input
    pointnet_sampling: str = "random"  # or "fps" (farthest point)
    grid_size: list[int] = field(default_factory=lambda: [64, 64, 16])  # PointGrid cells
    grid_points: int = 4  # K points kept per PointGrid cell
    grid_extent: list[float] = field(default_factory=lambda: [-40.0, 40.0, -40.0, 40.0, -3.0, 3.0])


@dataclass
class ModelConfig:
    width: float = 1.0  # channel counts x this (same layers); 1: the paper's, FlowNetS weights fit
    translation: str = "strided"  # Translation Sub-Network's layers (models.deeppco)


@dataclass
class TrainConfig:
    epochs: int = 30  # Section V-B
    batch_size: int = 8  # Section V-B
    lr: float = 1e-4  # Section V-B
    lr_step: int = 10  # halve the rate every 10 epochs (Section V-B)
    lr_gamma: float = 0.5
    lr_schedule: str = "step"  # x lr_gamma every lr_step epochs (V-B), or "cosine" to zero
    betas: list[float] = field(default_factory=lambda: [0.9, 0.999])  # Adam (Section V-B)
    k: float = 100.0  # orientation weight of the loss, Eq. (6)
    # --- the suite's additions: off here (the paper), switched on by quick and tiny ---
    dropout: float | None = None  # FC heads; None: each model's own rate (the paper gives none)
    reverse_aug: bool = False  # add each pair reversed with the inverted pose
    mirror_aug: bool = False  # add each pair mirrored left-right (pco.training.augment)
    skips: list[int] = field(default_factory=lambda: [1])  # training pairs (i, i + Δi) (PairDataset)
    skips_in_range: bool = False  # longer skips only up to the fastest first-skip step
    yaw_aug: float = 0.0  # deg: each pair turned about z by up to this (augment.YawRotated)
    scale_aug: float = 0.0  # each pair's world scaled by exp(+-this) at most (augment.ScaledWorld)
    speed_balance: float = 0.0  # pairs drawn by their step's density^-this (training.sampling)
    weight_decay: float = 0.0  # decoupled weight decay (AdamW) per step, x lr; 0: Adam as V-B
    val_fraction: float = 0.0  # held-out tail of each training drive; 0: keep the last epoch
    standardize: bool = False  # inputs standardized by two training-set scalars (PoseModel)
    num_workers: int = 0
    seed: int = 0
    seeds: list[int] = field(default_factory=lambda: [0, 1, 2, 3, 4])  # ablation repeats
    flownet_weights: str | None = None  # FlowNetS checkpoint for transfer learning
    amp: bool = True  # mixed precision where it pays and is exact enough (train.mixed_precision)
    # beyond the paper (notebook 08): each training pair, at this fraction, from scans corrupted
    # by one of these (``pco.data.corruptions``, "kind-level"), the same pair each epoch
    corruption_aug: list[str] = field(default_factory=list)
    corruption_fraction: float = 0.5


@dataclass
class EvalConfig:
    # KITTI devkit segments (m); tiny drives are ~40 m long, so its profile uses short ones
    segment_lengths: list[float] = field(
        default_factory=lambda: [100.0, 200.0, 300.0, 400.0, 500.0, 600.0, 700.0, 800.0])
    icp_voxel_size: float = 1.0  # m, KISS-ICP's default for a 100 m range
    icp_max_range: float = 100.0  # m


@dataclass
class TablesConfig:
    """How the ablations of Section V-F are built (what the reproduction trains for them)."""

    # Table II: each sub-network trained alone (the paper's way); False: DeepPCO's two heads
    subnetworks_alone: bool = True


@dataclass
class Config:
    name: str = DEFAULT_PROFILE
    data: DataConfig = field(default_factory=DataConfig)
    sensor: SensorConfig = field(default_factory=SensorConfig)
    encoding: EncodingConfig = field(default_factory=EncodingConfig)
    model: ModelConfig = field(default_factory=ModelConfig)
    train: TrainConfig = field(default_factory=TrainConfig)
    eval: EvalConfig = field(default_factory=EvalConfig)
    tables: TablesConfig = field(default_factory=TablesConfig)
    prior: PriorConfig = field(default_factory=PriorConfig)
    robustness: RobustnessConfig = field(default_factory=RobustnessConfig)
    curve: CurveConfig = field(default_factory=CurveConfig)
    # model name -> train settings that replace cfg.train's for that model (for_model)
    recipes: dict[str, dict[str, Any]] = field(default_factory=dict)

    @property
    def uses_real_kitti(self) -> bool:
        return self.data.kitti_root is not None

    @property
    def validates(self) -> bool:
        """Whether the trainings hold anything out to choose on (``data.val`` or the tails)."""
        return bool(self.data.val) or self.train.val_fraction > 0

    @property
    def held_out(self) -> list[str]:
        """``data.held_out``'s drives that this data has (real KITTI: those up to 10)."""
        return kitti_ids(self.data.held_out) if self.uses_real_kitti else list(self.data.held_out)

    @property
    def unseen(self) -> list[str]:
        """``data.unseen``'s drives of drawn styles: the synthetic world's alone (none on KITTI)."""
        return [] if self.uses_real_kitti else list(self.data.unseen)

    @property
    def drives(self) -> list[str]:
        """Every drive to generate and encode: ``data.sequences``, ``held_out``, ``unseen``."""
        return list(dict.fromkeys([*self.data.sequences, *self.held_out, *self.unseen]))

    @property
    def data_root(self) -> Path:
        """The KITTI-layout folder every stage reads (real or simulated)."""
        root = self.data.kitti_root or self.data.synthetic_root
        return Path(root) if root else work_root() / "data" / f"synthetic-{self.name}"

    @property
    def cache_dir(self) -> Path:
        return work_root() / "cache"

    @property
    def runs_dir(self) -> Path:
        return work_root() / "runs"

    @property
    def results_dir(self) -> Path:
        return work_root() / "results"

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def _merge(obj: Any, values: dict[str, Any], where: str) -> None:
    """Set dataclass fields from a nested dict, refusing unknown names and wrong types."""
    fields = {f.name: f for f in dataclasses.fields(obj)}
    for key, value in values.items():
        if key not in fields:
            raise ConfigError(f"{where}: unknown setting '{key}' (known: {', '.join(fields)})")
        current = getattr(obj, key)
        if isinstance(current, dict):  # recipes: merged per model, each checked by _validate
            if not isinstance(value, dict):
                raise ConfigError(f"{where}.{key}: expected a mapping, got {value!r}")
            for name, entry in value.items():
                if not isinstance(entry, dict):
                    raise ConfigError(f"{where}.{key}.{name}: expected a mapping of train "
                                      f"settings, got {entry!r}")
                current[name] = {**current.get(name, {}), **entry}
            continue
        if dataclasses.is_dataclass(current):
            if not isinstance(value, dict):
                raise ConfigError(f"{where}.{key}: expected a mapping, got {value!r}")
            _merge(current, value, f"{where}.{key}")
            continue
        setattr(obj, key, _coerce(value, current, f"{where}.{key}"))


def _coerce(value: Any, current: Any, where: str) -> Any:
    """Accept a value of the field's type (ints for floats; strings for sequence ids)."""
    if value is None:
        return value
    if current is None:  # an optional number (train.dropout): numbers only
        if isinstance(value, bool) or not isinstance(value, (int, float, str)):
            raise ConfigError(f"{where}: expected a number, got {value!r}")
        return value
    if isinstance(current, bool):
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: expected true/false, got {value!r}")
        return value
    if isinstance(current, (int, float)):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{where}: expected a number, got {value!r}")
        if isinstance(current, int) and not float(value).is_integer():
            raise ConfigError(f"{where}: expected an integer, got {value!r}")
        return type(current)(value)
    if isinstance(current, list):
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{where}: expected a list, got {value!r}")
        # data.test: [4, 10] -> KITTI's "04", "10" (the data section's lists of drives)
        sequences = where.split(".")[-2] == "data" and where.split(".")[-1] != "train_speeds"
        return [f"{v:02d}" if isinstance(v, int) and sequences else v for v in value]
    if isinstance(current, str) and not isinstance(value, str):
        raise ConfigError(f"{where}: expected text, got {value!r}")
    return value


def _validate(cfg: Config) -> None:
    e, t, d = cfg.encoding, cfg.train, cfg.data
    checks = [
        (e.height > 0 and e.width > 0, "encoding.height/width must be positive"),
        (e.fov_up > e.fov_down, "encoding.fov_up must be above encoding.fov_down"),
        (e.max_range > 0, "encoding.max_range must be positive"),
        (e.normalization in ("inverse", "linear"), "encoding.normalization: inverse|linear"),
        (e.depth_dtype in DEPTH_DTYPES, f"encoding.depth_dtype: {'|'.join(DEPTH_DTYPES)}"),
        (e.pointnet_sampling in ("random", "fps"), "encoding.pointnet_sampling: random|fps"),
        (len(e.grid_size) == 3, "encoding.grid_size needs 3 numbers"),
        (len(e.grid_extent) == 6, "encoding.grid_extent needs 6 numbers"),
        (t.epochs >= 1 and t.batch_size >= 1, "train.epochs and train.batch_size must be >= 1"),
        (t.lr > 0, "train.lr must be positive"), (t.lr_schedule in ("step", "cosine"),
                                                  "train.lr_schedule: step|cosine"),
        (t.weight_decay >= 0, f"train.weight_decay: at least 0, got {t.weight_decay}"),
        (t.dropout is None or (isinstance(t.dropout, (int, float)) and 0 <= t.dropout < 1),
         "train.dropout must be empty or in [0, 1)"),
        (cfg.model.width > 0, "model.width must be positive"),
        (cfg.model.translation in TRANSLATIONS, f"model.translation: {'|'.join(TRANSLATIONS)}"),
        (0.0 <= t.val_fraction < 1.0, "train.val_fraction must be in [0, 1)"),
        (0.0 <= t.yaw_aug <= 180.0, "train.yaw_aug must be in [0, 180] degrees"),
        (0.0 <= t.scale_aug <= 1.0, "train.scale_aug must be in [0, 1] (a log scale factor)"),
        (0.0 <= t.speed_balance <= 1.0, "train.speed_balance must be in [0, 1] (a power)"),
        (bool(t.skips) and all(isinstance(k, int) and k >= 1 for k in t.skips)
         and len(set(t.skips)) == len(t.skips), "train.skips must be distinct integers >= 1"),
        (0.0 < t.corruption_fraction <= 1.0, "train.corruption_fraction must be in (0, 1]"),
        (d.frames >= 2, "data.frames must be at least 2 (a pair)"),
        (set(d.train) <= set(d.sequences), "data.train must be a subset of data.sequences"),
        (set(d.test) <= set(d.sequences), "data.test must be a subset of data.sequences"),
        (set(d.val) <= set(d.sequences), "data.val must be a subset of data.sequences"),
        (not set(d.val) & (set(d.train) | set(d.test)),
         "data.val must share no drive with data.train or data.test"),
        (all(s.isdigit() for s in d.held_out) and (d.val or not d.held_out)
         and not set(d.held_out) & {*d.train, *d.test, *d.val}, "data.held_out: sequence "
         "numbers, with data.val (which picks the epoch), sharing no drive with it, data.train "
         "or data.test"),
        (all(s.isdigit() and int(s) >= FIRST_DRAWN for s in d.unseen) and (d.val or not d.unseen)
         and not set(d.unseen) & {*d.train, *d.test, *d.val, *d.held_out}, "data.unseen: drawn "
         f"styles' sequence numbers (from {FIRST_DRAWN} on), with data.val (which picks the "
         "epoch), sharing no drive with it, data.train, data.test or data.held_out"),
        (not d.train_speeds or (len(d.train_speeds) == 2
                                and all(isinstance(v, (int, float)) for v in d.train_speeds)
                                and 0 < d.train_speeds[0] < d.train_speeds[1]),
         "data.train_speeds: empty or [low, high] m/frame with 0 < low < high"),
        (all(x > 0 for x in cfg.eval.segment_lengths), "eval.segment_lengths must be positive"),
        (cfg.sensor.beams >= 1 and cfg.sensor.azimuth_steps >= 8, "sensor.beams/azimuth_steps"),
        (cfg.prior.fit in FIT_CRITERIA, f"prior.fit: {'|'.join(FIT_CRITERIA)}"),
        (cfg.prior.trigger >= 0 and cfg.prior.margin >= 0,
         "prior.trigger and prior.margin must be >= 0"),
        (cfg.prior.floor is None or isinstance(cfg.prior.floor, (int, float)),
         "prior.floor: a number (constant velocity's fit below which DeepPCO's guess is tried) "
         "or null"),
        (cfg.curve.steps >= 1 and cfg.curve.seeds and cfg.curve.pairs and min(cfg.curve.pairs) >= 1,
         "curve.steps, curve.seeds and curve.pairs must be given and positive"),
        (not {*cfg.curve.held_out, *cfg.curve.train} & set(d.test),
         "curve.held_out and curve.train must not hold a test drive (data.test)"),
    ]
    for ok, message in checks:
        if not ok:
            raise ConfigError(f"profile '{cfg.name}': {message}")
    if t.flownet_weights:
        if not Path(t.flownet_weights).is_file():
            raise ConfigError(f"profile '{cfg.name}': train.flownet_weights: no such file "
                              f"{t.flownet_weights}")
        if cfg.model.width != 1.0:
            raise ConfigError(f"profile '{cfg.name}': train.flownet_weights: pretrained FlowNetS "
                              f"fits only the exact network (model.width 1), this profile has "
                              f"model.width {cfg.model.width:g}")
    if t.corruption_aug:
        from pco.data.corruptions import CorruptionError, parse

        try:
            [parse(c) for c in t.corruption_aug]
        except CorruptionError as exc:
            raise ConfigError(f"profile '{cfg.name}': train.corruption_aug: {exc}") from None
    _validate_recipes(cfg)


def _validate_recipes(cfg: Config) -> None:
    """Every recipe names a model and train settings of the right type."""
    if not cfg.recipes:
        return
    from pco.models import names  # only here: a profile without recipes never imports torch

    for model, entry in cfg.recipes.items():
        if model not in names():
            raise ConfigError(f"profile '{cfg.name}': recipes.{model}: no such model "
                              f"(known: {', '.join(names())})")
        probe = copy.deepcopy(cfg.train)
        _merge(probe, entry, f"recipes.{model}")


#: the training that defines a model name beyond its network, under any profile's recipe
MODEL_TRAINING = {
    # DeepPCO trained on scans corrupted as in the robustness study, one level per kind
    # (the middle of each range of notebook 08), half the pairs corrupted
    "deeppco_augmented": {"corruption_aug": ["noise-0.1", "dropout-0.6", "beams-16",
                                             "fog-50", "motion-1"]},
}


def for_model(cfg: Config, model_name: str) -> Config:
    """``cfg`` with the profile's recipe for ``model_name`` applied to ``cfg.train``.

    A recipe (``recipes: {two_stream: {reverse_aug: false}}``) is how a profile gives one
    model settings of its own, chosen on validation; every other model keeps ``cfg.train``.
    A model defined by its training (``MODEL_TRAINING``) gets that first.
    Applying it twice changes nothing, so a run's saved config resolves to itself.
    """
    entry = {**MODEL_TRAINING.get(model_name, {}), **cfg.recipes.get(model_name, {})}
    if not entry:
        return cfg
    out = copy.deepcopy(cfg)
    _merge(out.train, entry, f"recipes.{model_name}")
    _validate(out)
    return out


#: the sections a trained run does not depend on (how it is evaluated or studied)
NOT_TRAINING = ("eval", "tables", "prior", "robustness", "curve")


def training_identity(values: dict[str, Any]) -> dict[str, Any]:
    """What decides a trained run, from a saved or current ``Config.to_dict()``: the
    settings a newer pco added read at their defaults, the evaluation sections left out,
    so a run stays found when only those change."""
    cfg = Config()
    _merge(cfg, {k: v for k, v in values.items() if k not in NOT_TRAINING}, "run config")
    out = cfg.to_dict()
    for key in NOT_TRAINING:
        out.pop(key)
    for key in ("held_out", "unseen", "cache_only"):  # only scored on; which scans stay on disk
        out["data"].pop(key)
    return out


def _unflatten(overrides: dict[str, Any]) -> dict[str, Any]:
    """{"train.epochs": 3} -> {"train": {"epochs": 3}}; nested dicts pass through."""
    nested: dict[str, Any] = {}
    for key, value in overrides.items():
        node = nested
        *parents, leaf = key.split(".")
        for p in parents:
            node = node.setdefault(p, {})
        node[leaf] = value
    return nested


def load_config(profile: str | None = None, overrides: dict[str, Any] | None = None) -> Config:
    """The resolved config of a profile (``PCO_PROFILE``, default ``quick``).

    ``PCO_KITTI_ROOT`` points at real KITTI odometry (the folder holding
    ``sequences/`` and ``poses/``); without it the synthetic dataset is used.
    ``PCO_FLOWNET_WEIGHTS`` is a pretrained FlowNetS checkpoint (``train.flownet_weights``),
    so that the notebooks a reproduction executes find the runs it trained.
    """
    name = profile or os.environ.get("PCO_PROFILE") or DEFAULT_PROFILE
    path = Path(name)
    if path.suffix not in (".yaml", ".yml"):
        path = PROFILES_DIR / f"{name}.yaml"
    if not path.is_file():
        raise ConfigError(
            f"profile '{name}': no file {path} (profiles: {', '.join(PROFILES)}, or a .yaml path)"
        )
    try:
        values = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML ({exc})") from None
    if not isinstance(values, dict):
        raise ConfigError(f"{path}: expected a mapping at the top level")
    cfg = Config(name=str(values.pop("name", path.stem)))
    _merge(cfg, values, path.name)
    root = os.environ.get("PCO_KITTI_ROOT")
    if root:
        cfg.data.kitti_root = root
    weights = os.environ.get("PCO_FLOWNET_WEIGHTS")  # what --flownet-weights sets
    if weights:
        cfg.train.flownet_weights = weights
    if overrides:
        _merge(cfg, _unflatten(overrides), "override")
    if cfg.uses_real_kitti:  # the synthetic world's drives past 10: KITTI has no poses there
        d = cfg.data
        d.sequences, d.train = kitti_ids(d.sequences), kitti_ids(d.train)
    _validate(cfg)
    return cfg


def parse_sequences(text: str) -> list[str]:
    """'00-03,05' -> ['00', '01', '02', '03', '05']."""
    out: list[str] = []
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        if "-" in part:
            lo, hi = part.split("-", 1)
            if not (lo.isdigit() and hi.isdigit()) or int(lo) > int(hi):
                raise ConfigError(f"sequences: bad range '{part}' (expected e.g. 00-10)")
            out += [f"{i:02d}" for i in range(int(lo), int(hi) + 1)]
        elif part.isdigit():
            out.append(f"{int(part):02d}")
        else:
            raise ConfigError(f"sequences: '{part}' is not a sequence number")
    return out
