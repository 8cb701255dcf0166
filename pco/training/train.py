"""Training (Section V-B): Adam, a step schedule, the loss of Eq. (6) on every sub-network.

    run = fit(cfg, "deeppco")          # or: python -m pco train --model deeppco
    run.model, run.history, run.dir    # best-epoch weights, one dict per epoch, the run folder

``fit`` reads as its steps: processes, data, model, optimiser and schedule, resume (or a
new run folder), then per epoch the epoch itself (``pco.training.epoch.train_one_epoch``), validate
and checkpoint.

The paper's settings are the ``paper`` profile: Adam (beta1 0.9, beta2 0.999),
learning rate 1e-4 halved every 10 epochs (Section V-B's "50 % weight decay for every
10 epochs", read as a step schedule of the rate), 30 epochs, batch 8, shuffled, loss
``L = MSE(p) + k MSE(q)`` with k = 100 applied to the 6-DoF output of each
supervised sub-network (DeepPCO trains both of its branches on the full target),
the weights of the last epoch. The suite's additions are named options
(``cfg.train``, off by default, switched on by the quick and tiny profiles), and a
profile may give one model a recipe of its own (``pco.config.profile.for_model``):

- ``val_fraction``: the best epoch on a validation split (``pco.training.splits.tail_split``:
  the held-out tail of each training sequence; test sequences never take part) is
  kept instead of the last, because scores swing between epochs;
- ``reverse_aug`` (each training pair also reversed, with the inverted pose) and
  ``mirror_aug`` (each also mirrored left-right, ``pco.training.augment``);
- ``standardize``: inputs standardized by two training-set scalars (``PoseModel``);
- ``dropout``: one rate for every FC head (the paper gives none);

and, whatever the options:

- a run folder ``runs/<timestamp>-<model>/`` (+ ``latest`` and ``latest-<model>``
  links) holding ``config.yaml``, ``run.json``, ``metrics.jsonl``, ``checkpoint.pt``
  (last epoch, everything needed to resume) and ``best.pt``, written atomically;
- exact resume: model, optimizer, schedule, AMP scaler, epoch, best value and every
  RNG state are restored, and the shuffling order of epoch e depends only on
  (seed, e), so a resumed CPU run ends with the weights of an uninterrupted one;
- one code path for one process and for ``torchrun`` (DistributedDataParallel):
  the *global* batch stays ``cfg.train.batch_size`` (each of W processes takes
  ``batch_size // W``), so W processes step exactly like one process would;
- a finished run drops the optimizer state from ``checkpoint.pt`` (it is twice the
  weights; ``best.pt`` and the last weights stay), so training it further restarts
  Adam's moments, and says so.

Data are generated and encoded before training starts, never during it (two jobs
on two cores slowed training ~15x in a prototype).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from torch import nn
from torch.utils.data import DataLoader, DistributedSampler

from pco.config.profile import Config, for_model, relative_path
from pco.config.progress import show_progress
from pco.models import flownet_start
from pco.training import distributed as dist_
from pco.training.epoch import (evaluate_loss, mixed_precision, pose_loss, precision_name,
                       train_one_epoch)
from pco.training.runs import (TrainError, append_metrics, atomic_save, capture_rng, link_latest,
                      load_checkpoint, load_model, new_run_dir, read_metrics, restore_rng,
                      rewrite_metrics, seed_all, write_json, write_yaml)
from pco.training.sampling import SpeedBalancedSampler, pair_steps, speed_weights
from pco.training.splits import Split
from pco.training.training_data import TrainingSets, prepare_data, training_sets

__all__ = ["Run", "TrainError", "evaluate_loss", "fit", "load_model", "pose_loss",
           "mixed_precision", "precision_name", "read_metrics", "train_one_epoch"]


@dataclass
class Run:
    """The result of ``fit``: ``model`` holds the best-epoch weights (the last without val)."""

    dir: Path | None
    model_name: str
    model: nn.Module
    history: list[dict] = field(default_factory=list)
    best_epoch: int = 0
    best_val: float | None = None
    input_shape: tuple = ()
    split: Split | None = None
    replica_max_diff: float | None = None  # DDP: largest weight difference between ranks

    @property
    def train_losses(self) -> list[float]:
        return [h["train_loss"] for h in self.history]

    @property
    def val_losses(self) -> list[float | None]:
        return [h["val_loss"] for h in self.history]


def fit(cfg: Config, model_name: str, *, runs_dir: Path | str | None = None,
        run_dir: Path | str | None = None, resume: bool = False,
        train_sequences: list[str] | None = None, split: Split | None = None,
        window: int | None = None, model_options: dict | None = None,
        max_steps: int | None = None, checkpoints: bool = True, device: str | None = None,
        progress: bool | None = None, verbose: bool = True, stop_after: int | None = None
        ) -> Run:
    """Train ``model_name`` on ``cfg.data.train`` (or ``train_sequences``) and return a Run.

    runs_dir: where ``<timestamp>-<model>/`` and the ``latest`` links go (cfg.runs_dir).
    run_dir: an explicit run folder instead (no links); with ``resume=True`` the folder
        whose ``checkpoint.pt`` is continued (train.epochs may be raised to train longer).
    split: training/validation pieces (default: ``tail_split`` with cfg.train.val_fraction).
    window: sub-sequence length T of sequence models (DeepVO); default ``window_for``.
    max_steps: stop each epoch after this many optimizer steps (smoke runs, the DDP test).
    stop_after: stop after this epoch, as an interruption would (a time-limited job): the
        checkpoint keeps everything a resume needs, optimizer state included.
    checkpoints: False writes only config and metrics (cross-validation folds).
    progress: tqdm bars; None shows them on a terminal and in Jupyter.
    """
    cfg = for_model(cfg, model_name)  # the profile's recipe for this model, if it has one
    env = _processes(cfg, device)
    data = _data(cfg, model_name, env, list(train_sequences or cfg.data.train), split, window,
                 progress)
    s = _model(cfg, model_name, env, data, model_options, resume, verbose)
    _optimiser_and_schedule(s)
    if resume:
        _resume(s, run_dir, verbose)
    elif env.rank == 0:
        _new_run(s, run_dir, runs_dir)
    _write_run(s, verbose)
    net, loader, sampler = _loader(s)
    show = show_progress(progress) and env.rank == 0  # bars on a terminal and in Jupyter
    for epoch in range(s.start_epoch, cfg.train.epochs):
        lr, train_loss, stats = _epoch(s, net, loader, sampler, epoch, max_steps, show)
        record, score = _validate(s, epoch, lr, train_loss, stats)
        rng = capture_rng(env.world)  # collective: every rank takes part
        if env.rank == 0:
            _checkpoint(s, record, score, rng, checkpoints, verbose)
        if stop_after is not None and epoch + 1 >= stop_after:
            break
    return _finish(s)


@dataclass
class _Training:
    """What the steps of one ``fit`` share: its data, model, optimiser, run folder, best epoch."""

    cfg: Config
    model_name: str
    env: dist_.Env
    data: TrainingSets
    options: dict
    model: nn.Module
    amp_dtype: torch.dtype | None
    channels_last: bool
    optimizer: torch.optim.Optimizer | None = None
    scheduler: torch.optim.lr_scheduler.LRScheduler | None = None
    scaler: torch.amp.GradScaler | None = None
    run_dir: Path | None = None
    start_epoch: int = 0
    best_val: float | None = None
    best_epoch: int = 0
    best_state: dict | None = None
    history: list[dict] = field(default_factory=list)


def _processes(cfg: Config, device: str | None) -> dist_.Env:
    """This process among the torchrun ones (or alone), seeded; the global batch must split."""
    t = cfg.train
    env = dist_.setup(device)
    if t.batch_size % env.world:
        raise TrainError(f"train.batch_size={t.batch_size} is not divisible by the "
                         f"{env.world} processes (the global batch is split evenly)")
    seed_all(t.seed + env.rank)
    return env


def _data(cfg: Config, model_name: str, env: dist_.Env, sequences: list[str],
          split: Split | None, window: int | None, progress: bool | None) -> TrainingSets:
    """Data step: the dataset and its cache made by rank 0 (before training, never during
    it), then every rank's training and validation sets."""
    held_out = list(cfg.data.val) if split is None else []  # the default split reads them
    dist_.run_on_rank0(prepare_data, cfg, model_name, sequences, progress,
                       held_out)  # encode, then train
    return training_sets(cfg, model_name, sequences, split, window)


def _model(cfg: Config, model_name: str, env: dist_.Env, data: TrainingSets,
           model_options: dict | None, resume: bool, verbose: bool) -> _Training:
    """Model step: built from the config (FlowNetS weights unless resuming), input
    statistics, its precision and memory layout, on the device."""
    t, dev = cfg.train, env.device
    options = {**build_options(model_name, cfg), **(model_options or {})}
    model = _build(model_name, data.input_shape, options, None if resume else t.flownet_weights,
                   verbose and env.rank == 0)
    if t.standardize and not resume:  # a resumed model brings its statistics in its weights
        model.set_input_normalization(*input_statistics(data.train))
    amp_dtype = mixed_precision(dev, model) if t.amp else None
    # NHWC suits tensor cores (2-D pairs only); on a CPU it was slower in bf16 (measured)
    channels_last = dev.type == "cuda" and amp_dtype is not None and len(data.input_shape) == 3
    model.to(dev)
    if channels_last:
        model.to(memory_format=torch.channels_last)
    return _Training(cfg, model_name, env, data, options, model, amp_dtype, channels_last)


def _optimiser_and_schedule(s: _Training) -> None:
    """Adam, the schedule (``train.lr_schedule``: halved every ``lr_step`` epochs, Section
    V-B, or a cosine to zero over the epochs) and, for float16, a scaler."""
    t = s.cfg.train
    s.optimizer = _adam(s.model, t, s.env.device)
    if t.lr_schedule == "cosine":  # the last epochs at a small rate: the weights settle
        s.scheduler = torch.optim.lr_scheduler.CosineAnnealingLR(s.optimizer, T_max=t.epochs)
    else:
        s.scheduler = torch.optim.lr_scheduler.StepLR(s.optimizer, step_size=t.lr_step,
                                                      gamma=t.lr_gamma)
    s.scaler = torch.amp.GradScaler("cuda") if s.amp_dtype == torch.float16 else None


def _resume(s: _Training, run_dir: Path | str | None, verbose: bool) -> None:
    """Resume step: model, optimiser, schedule, scaler, epoch, best and RNG states from
    ``run_dir/checkpoint.pt``."""
    rank, world = s.env.rank, s.env.world
    if run_dir is None:
        raise TrainError("resume=True needs run_dir (the run folder to continue)")
    s.run_dir = Path(run_dir)
    state = load_checkpoint(s.run_dir / "checkpoint.pt", s.model_name)
    s.model.load_state_dict(state["model"])
    if state.get("optimizer") is not None:
        s.optimizer.load_state_dict(state["optimizer"])
    elif verbose and rank == 0:
        print(f"{relative_path(s.run_dir)}: finished run without optimizer state; Adam "
              "restarts its moments for the further epochs", flush=True)
    s.scheduler.load_state_dict(state["scheduler"])
    if s.scaler is not None and state.get("scaler"):
        s.scaler.load_state_dict(state["scaler"])
    s.start_epoch, s.best_val, s.best_epoch = state["epoch"], state["best_val"], state["best_epoch"]
    s.history = state["history"]
    restore_rng(state["rng"], rank, world)
    for stale in s.run_dir.glob(".*.tmp-*") if rank == 0 else ():  # a run killed mid-write
        stale.unlink(missing_ok=True)


def _new_run(s: _Training, run_dir: Path | str | None, runs_dir: Path | str | None) -> None:
    """A new run folder (rank 0): ``run_dir``, or a timestamped one in ``runs_dir`` with the
    ``latest`` links (an explicit folder, a CV fold or a test, gets none)."""
    s.run_dir = Path(run_dir) if run_dir else new_run_dir(runs_dir or s.cfg.runs_dir,
                                                          s.model_name)
    s.run_dir.mkdir(parents=True, exist_ok=True)
    if run_dir is None:
        link_latest(s.run_dir, s.model_name)


def _write_run(s: _Training, verbose: bool) -> None:
    """The run's config.yaml, run.json and metrics log so far (rank 0), and what it trains."""
    if s.env.rank != 0:
        return
    d, dev, world = s.data, s.env.device, s.env.world
    meta = {"model": s.model_name, "input_shape": list(d.input_shape), "window": d.window,
            "options": s.options, "train_sequences": d.sequences, "split": d.split.to_dict(),
            "world_size": world, "device": str(dev),
            "amp": precision_name(s.amp_dtype) if s.amp_dtype else None,
            "flownet": flownet_start(s.model_name, s.cfg.train.flownet_weights)}
    write_yaml(s.run_dir / "config.yaml", s.cfg.to_dict())
    write_json(s.run_dir / "run.json", meta)
    rewrite_metrics(s.run_dir / "metrics.jsonl", s.history)  # drops epochs past the checkpoint
    if verbose:
        n_train, n_val = len(d.train), len(d.val) if d.val is not None else 0
        print(f"run folder: {relative_path(s.run_dir)}\ntraining {s.model_name} "
              f"{d.input_shape} on {dev} in {precision_name(s.amp_dtype)}"
              f" x{world}: {n_train} training / {n_val} validation samples,"
              f" epochs {s.start_epoch + 1}-{s.cfg.train.epochs}", flush=True)


def _loader(s: _Training):
    """(the model DDP wraps when there are several processes, the loader of each process's
    share of the global batch, its sampler)."""
    t, env = s.cfg.train, s.env
    net = dist_.wrap(s.model, env)
    sampler = DistributedSampler(s.data.train, num_replicas=env.world, rank=env.rank,
                                 shuffle=True, seed=t.seed)  # epoch e's order: (seed, e) only
    if t.speed_balance:  # rare speeds drawn more often (pco.training.sampling)
        weights = speed_weights(pair_steps(s.data.train), t.speed_balance)
        sampler = SpeedBalancedSampler(weights, t.seed, env.world, env.rank)
    loader = DataLoader(s.data.train, batch_size=t.batch_size // env.world, sampler=sampler,
                        num_workers=t.num_workers, pin_memory=env.device.type == "cuda",
                        persistent_workers=t.num_workers > 0)
    return net, loader, sampler


def _epoch(s: _Training, net, loader, sampler, epoch: int, max_steps: int | None,
           show: bool) -> tuple[float, float, dict]:
    """Epoch step: one pass in this epoch's order (its bar, if shown); (learning rate, mean
    training loss over every process, ``train_one_epoch``'s numbers)."""
    from tqdm.auto import tqdm

    t = s.cfg.train
    sampler.set_epoch(epoch)
    lr = s.optimizer.param_groups[0]["lr"]
    total = len(loader) if max_steps is None else min(len(loader), max_steps)
    with tqdm(total=total, desc=f"epoch {epoch + 1}/{t.epochs}", unit="batch",
              disable=not show, leave=False) as bar:
        stats = train_one_epoch(net, loader, s.optimizer, k=t.k, device=s.env.device,
                                scaler=s.scaler, amp_dtype=s.amp_dtype, max_steps=max_steps,
                                bar=bar, channels_last=s.channels_last)
    return lr, dist_.all_mean(stats["loss"]), stats


def _validate(s: _Training, epoch: int, lr: float, train_loss: float, stats: dict
              ) -> tuple[dict, float]:
    """Validate step: Eq. (6) on the validation set, the schedule's step, the best epoch so
    far (its weights kept); (the epoch's record, now in the history, its score)."""
    t, env, val_ds = s.cfg.train, s.env, s.data.val
    val = (evaluate_loss(s.model, val_ds, k=t.k, device=env.device, rank=env.rank,
                         world=env.world) if val_ds is not None else {"val_loss": None})
    s.scheduler.step()  # once per epoch (Section V-B)
    score = val["val_loss"] if val["val_loss"] is not None else train_loss
    # without a validation split the last epoch is kept (the paper's choice)
    improved = val_ds is None or s.best_val is None or score < s.best_val
    if improved:
        s.best_val, s.best_epoch = score, epoch + 1
        s.best_state = {k: v.detach().to("cpu", copy=True)
                        for k, v in s.model.state_dict().items()}
    record = {"epoch": epoch + 1, "lr": lr, "train_loss": train_loss, **val,
              "samples_per_s": stats["samples_per_s"] * env.world,
              "seconds": stats["seconds"], "best": improved}
    s.history.append(record)
    return record, score


def _checkpoint(s: _Training, record: dict, score: float, rng, checkpoints: bool,
                verbose: bool) -> None:
    """Checkpoint step (rank 0): the metrics line, ``best.pt`` when the epoch is the best,
    ``checkpoint.pt`` with all a resume needs (no optimizer state once finished)."""
    append_metrics(s.run_dir / "metrics.jsonl", record)
    epoch, epochs = record["epoch"], s.cfg.train.epochs
    if checkpoints:
        d = s.data
        weights = {"model_name": s.model_name, "input_shape": list(d.input_shape),
                   "options": s.options, "window": d.window, "model": s.model.state_dict()}
        if record["best"]:
            atomic_save({**weights, "epoch": epoch, "val_loss": score}, s.run_dir / "best.pt")
        last = epoch == epochs  # finished: the optimizer state is not kept
        atomic_save({**weights, "optimizer": None if last else s.optimizer.state_dict(),
                     "scheduler": s.scheduler.state_dict(),
                     "scaler": s.scaler.state_dict() if s.scaler else None,
                     "epoch": epoch, "best_val": s.best_val, "best_epoch": s.best_epoch,
                     "history": s.history, "rng": rng}, s.run_dir / "checkpoint.pt")
    if verbose:
        _print_epoch(record, epochs)


def _finish(s: _Training) -> Run:
    """The replicas' agreement (DDP), and the best epoch's weights handed back in a Run."""
    env, model = s.env, s.model
    diff = dist_.replica_max_diff(model) if env.world > 1 else None
    if env.rank == 0 and diff is not None:
        write_json(s.run_dir / "replicas.json", {"world_size": env.world, "max_abs_diff": diff})
    best_state = s.best_state
    if (best_state is None and s.best_epoch and s.best_epoch < s.cfg.train.epochs
            and s.run_dir is not None):  # resumed after its best epoch: that one is on disk
        best_state = torch.load(s.run_dir / "best.pt", map_location="cpu")["model"]
    if best_state is not None:
        model.load_state_dict(best_state)  # hand back the selected epoch, not the last
    return Run(dir=s.run_dir if env.rank == 0 else None, model_name=s.model_name, model=model,
               history=s.history, best_epoch=s.best_epoch, best_val=s.best_val,
               input_shape=s.data.input_shape, split=s.data.split, replica_max_diff=diff)


def _adam(model: nn.Module, t, dev: torch.device) -> torch.optim.Adam:
    """Adam (Section V-B), or AdamW with ``train.weight_decay`` (Loshchilov and Hutter: the
    decay apart from the gradient's moments); the fused kernel: one pass over the weights
    (~20% faster on CPU)."""
    fused = dev.type in ("cpu", "cuda")
    if t.weight_decay:
        return torch.optim.AdamW(model.parameters(), lr=t.lr, betas=tuple(t.betas),
                                 weight_decay=t.weight_decay, fused=fused)
    return torch.optim.Adam(model.parameters(), lr=t.lr, betas=tuple(t.betas), fused=fused)


def input_statistics(dataset, n: int = 256) -> tuple[float, float]:
    """Mean and standard deviation of the input values over n items spread evenly.

    The same items on every rank (no randomness), so DDP replicas agree.
    """
    index = np.linspace(0, len(dataset) - 1, min(n, len(dataset))).round().astype(int)
    x = torch.stack([dataset[int(i)][0] for i in np.unique(index)]).double()
    return float(x.mean()), float(x.std())


def build_options(model_name: str, cfg: Config) -> dict:
    """The options ``pco.models.build`` gets from the config: model.width for every model,
    model.translation for those with a Translation Sub-Network; train.dropout, when set, for
    those with dropout."""
    from pco.models import _REGISTRY  # the option names each model takes

    allowed = _REGISTRY[model_name][1] if model_name in _REGISTRY else ()
    options = {"width": cfg.model.width} if "width" in allowed else {}
    if "translation" in allowed:
        options["translation"] = cfg.model.translation
    if "dropout" in allowed and cfg.train.dropout is not None:
        options["dropout"] = cfg.train.dropout
    return options


def _build(model_name: str, input_shape: tuple, options: dict, flownet_weights: str | None,
           verbose: bool) -> nn.Module:
    """The model; FlowNetS weights (transfer learning) into the models with its encoder,
    every one of its ten layers from the file (a truncated file stops, naming its key)."""
    from pco.models import build, holds_flownet, load_flownet_weights

    model = build(model_name, input_shape, **options)
    if flownet_weights and holds_flownet(model_name):
        report = load_flownet_weights(model, flownet_weights, verbose=False, strict=True)
        if verbose:
            print(report)
    return model


def _print_epoch(r: dict, epochs: int) -> None:
    val = "" if r["val_loss"] is None else (
        f"  val {r['val_loss']:.4f} (t {r['val_t_rmse_m']:.3f} m, "
        f"r {r['val_r_rmse_deg']:.3f} deg)")
    print(f"epoch {r['epoch']}/{epochs}  train {r['train_loss']:.4f}{val}  lr {r['lr']:.2e}"
          f"  {r['samples_per_s']:.0f} samples/s  {r['seconds']:.1f} s"
          f"{'  *best' if r['best'] else ''}", flush=True)
