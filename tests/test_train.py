"""Training: the loss falls, seeds repeat, resume is exact, checkpoints are atomic,
2-process DDP matches one process, CV folds partition the data, bad values are named.

Most runs use Two-stream (the fastest registered model, ~30 ms a step here) on the
tiny synthetic drive; every other registered model takes one real step.
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from pco.cli.train import main as cli
from pco.config.profile import for_model, load_config
from pco.models import names
from pco.studies.crossval import parse_value
from pco.training.runs import TrainError, atomic_save, read_metrics
from pco.training.splits import Split, SplitError, kfold_splits, tail_split
from pco.training.train import evaluate_loss, fit, load_model, pose_loss
from pco.training.training_data import make_datasets

FAST = "two_stream"


@pytest.fixture(scope="module", autouse=True)
def one_thread():
    """One intra-op thread: tiny convs gain nothing from two, and a busy machine loses a lot."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.fixture(scope="module")
def data(tiny_root):
    """The tiny drives exist (fit encodes what it needs before it trains)."""
    return tiny_root


def _cfg(**overrides):
    return load_config("tiny", {"train.epochs": 1, **overrides})


def _states_equal(a: dict, b: dict, atol: float = 0.0) -> float:
    assert a.keys() == b.keys()
    return max((a[k].double() - b[k].double()).abs().max().item() for k in a)


def test_loss_falls_on_tiny(data, tmp_path):
    # Two-stream's recipe (no reverse augmentation: with it the mean target is zero)
    cfg = _cfg(**{"train.epochs": 3, "train.lr": 5e-4, "train.reverse_aug": False})
    torch.manual_seed(cfg.train.seed)
    run = fit(cfg, FAST, run_dir=tmp_path / "run", progress=False, verbose=False)
    train_ds, _ = make_datasets(cfg, FAST, run.split, 1, reverse_aug=False)
    from pco.models import build
    from pco.training.train import build_options

    torch.manual_seed(cfg.train.seed)
    untrained = build(FAST, run.input_shape, **build_options(FAST, cfg))
    untrained.set_input_normalization(run.model.input_mean.item(), run.model.input_std.item())
    dev = torch.device("cpu")
    before = evaluate_loss(untrained, train_ds, k=cfg.train.k, device=dev)["val_loss"]
    after = evaluate_loss(run.model, train_ds, k=cfg.train.k, device=dev)["val_loss"]
    y = torch.stack([train_ds[i][1] for i in range(len(train_ds))])
    mean_motion = pose_loss(y.mean(0).expand_as(y), y, k=cfg.train.k).item()
    print(f"tiny {FAST}: training-set loss (Eq. 6) {before:.4f} -> {after:.4f} (mean-motion "
          f"predictor {mean_motion:.4f}); epoch losses {[round(v, 4) for v in run.train_losses]}")
    # it learned, not merely moved: the training-set loss and the epoch loss at least halve
    # (tiny's one training drive runs at a nearly constant speed, so its mean motion is a
    # floor no 3-epoch run reaches there)
    assert after < 0.5 * before
    assert run.train_losses[-1] < 0.5 * run.train_losses[0]


BF16 = torch.backends.mkldnn.is_available() and torch.ops.mkldnn._is_mkldnn_bf16_supported()


def test_mixed_precision_per_device():
    from pco.models import build
    from pco.training.train import mixed_precision

    assert mixed_precision(torch.device("cuda")) == torch.float16  # with the gradient scaler
    assert mixed_precision(torch.device("cpu")) == (torch.bfloat16 if BF16 else None)
    for name, shape in (("pointgrid", (14, 16, 16, 4)), ("pointnet", (2, 64, 3)),
                        ("resnet18", (2, 16, 64))):  # 3-D convs, batch norm: float32 on the CPU
        assert mixed_precision(torch.device("cpu"), build(name, shape)) is None
    assert mixed_precision(torch.device("cpu"), build("deeppco", (2, 16, 64))) == \
        (torch.bfloat16 if BF16 else None)


def test_pco_bf16_0_trains_as_a_cpu_without_bfloat16(monkeypatch):
    from pco.models import build
    from pco.training.runs import TrainError
    from pco.training.train import mixed_precision

    model = build("deeppco", (2, 16, 64))
    monkeypatch.setenv("PCO_BF16", "0")
    assert mixed_precision(torch.device("cpu"), model) is None
    assert mixed_precision(torch.device("cuda"), model) == torch.float16  # a CPU switch only
    monkeypatch.setenv("PCO_BF16", "1")
    assert mixed_precision(torch.device("cpu"), model) == (torch.bfloat16 if BF16 else None)
    monkeypatch.setenv("PCO_BF16", "no")
    with pytest.raises(TrainError, match=r"^PCO_BF16='no': expected 0 \(train in float32\)"):
        mixed_precision(torch.device("cpu"), model)


def _autocast_models() -> list[str]:
    """The models the trainer runs under bfloat16 autocast on this CPU (none without bf16)."""
    from pco.config.profile import load_config
    from pco.models import build, input_shape
    from pco.training.train import mixed_precision

    enc = load_config("tiny").encoding
    return [n for n in names()
            if mixed_precision(torch.device("cpu"), build(n, input_shape(n, enc))) is not None]


@pytest.mark.skipif(not BF16, reason="this CPU has no native bfloat16 (AMX / AVX512-BF16)")
@pytest.mark.parametrize("name", _autocast_models() if BF16 else [])
def test_every_autocast_model_matches_float32(name):
    """Each model the trainer runs in bfloat16 gives heads within 2% (relative RMS) of
    float32. (The batch-norm and 3-D-conv models train in float32, test_mixed_precision_per_device:
    in bf16 oneDNN's Conv3d gave NaN for PointGrid and PointNet was 36% off.)"""
    from pco.config.profile import load_config
    from pco.models import build, input_shape
    from pco.training.train import mixed_precision

    enc = load_config("tiny").encoding
    torch.manual_seed(0)
    model = build(name, input_shape(name, enc), width=0.25).eval()  # no dropout: one function
    amp = mixed_precision(torch.device("cpu"), model)
    assert amp == torch.bfloat16
    x = torch.rand(4, *input_shape(name, enc))
    with torch.no_grad():
        ref = model(x, heads=True)
        with torch.autocast("cpu", dtype=amp):
            out = model(x, heads=True).float()
    rel = ((out - ref).norm() / ref.norm()).item()
    print(f"{name}: bfloat16 vs float32, relative RMS difference {rel:.4f}")
    assert torch.isfinite(out).all() and 0.0 < rel < 0.02


@pytest.mark.parametrize("name", ["pointnet", "pointgrid", "resnet18"])
def test_batch_norm_baselines_start_at_the_zero_motion(name):
    """Their output layer starts at zero (pco.models.base.zero_output): the first prediction
    is the zero motion, not the ~30 deg rotations of a default-initialised layer."""
    from pco.config.profile import load_config
    from pco.models import build, input_shape

    shape = input_shape(name, load_config("tiny").encoding)
    model = build(name, shape, width=0.25).train()
    x = torch.rand(4, *shape)
    assert torch.equal(model(x), torch.zeros(4, 6))
    loss = pose_loss(model(x, heads=True), torch.ones(4, 6), k=100.0)
    loss.backward()  # and it learns: the output layer gets a gradient at once
    last = [m for m in model.modules() if isinstance(m, torch.nn.Linear)][-1]
    assert last.weight.grad.abs().sum() > 0 and last.bias.grad.abs().sum() > 0


@pytest.mark.skipif(not BF16, reason="this CPU has no native bfloat16 (AMX / AVX512-BF16)")
def test_bf16_training_records_its_precision_and_learns(data, tmp_path):
    """train.amp on a bf16 CPU: run.json says bfloat16, the loss falls as in float32."""
    losses = {}
    for amp in (True, False):
        # no reverse augmentation: Two-stream's recipe (with it, the mean target is zero)
        cfg = _cfg(**{"train.epochs": 3, "train.lr": 5e-4, "train.amp": amp,
                      "train.reverse_aug": False})
        run = fit(cfg, FAST, run_dir=tmp_path / str(amp), progress=False, verbose=False)
        meta = json.loads((run.dir / "run.json").read_text())
        assert meta["amp"] == ("bfloat16" if amp else None)
        losses[amp] = run.train_losses
    print(f"epoch losses bf16 {losses[True]}, float32 {losses[False]}")
    assert losses[True][-1] < 0.9 * losses[True][0]
    assert abs(losses[True][-1] - losses[False][-1]) < 0.2 * losses[False][-1]


def test_run_folder(data, tmp_path):
    cfg = _cfg(**{"train.epochs": 2})
    run = fit(cfg, FAST, runs_dir=tmp_path, progress=False, verbose=False)
    assert run.dir.parent == tmp_path and run.dir.name.endswith(f"-{FAST}")
    for link in ("latest", f"latest-{FAST}"):
        assert (tmp_path / link).resolve() == run.dir.resolve()
    assert load_config(str(run.dir / "config.yaml")).to_dict() == cfg.to_dict()
    records = read_metrics(run.dir)
    assert [r["epoch"] for r in records] == [1, 2]
    keys = {"epoch", "lr", "train_loss", "val_loss", "samples_per_s", "seconds"}
    assert all(keys <= r.keys() for r in records)
    assert records[1]["lr"] == pytest.approx(cfg.train.lr * cfg.train.lr_gamma)  # StepLR, 1/epoch
    ckpt = torch.load(run.dir / "checkpoint.pt", weights_only=False)
    best = torch.load(run.dir / "best.pt", weights_only=False)
    assert ckpt["epoch"] == 2 and best["epoch"] == run.best_epoch
    assert best["val_loss"] == pytest.approx(min(r["val_loss"] for r in records))
    assert not list(run.dir.glob(".*tmp*"))
    x = torch.rand(3, *run.input_shape)
    with torch.no_grad():  # best.pt rebuilds the returned (best-epoch) network exactly
        assert torch.equal(load_model(tmp_path / "latest")(x), run.model.eval()(x))
    meta = json.loads((run.dir / "run.json").read_text())
    train, val = meta["split"]["train"], meta["split"]["val"]
    assert [p[0] for p in val] == cfg.data.train and train[0][2] == val[0][1]  # val is the tail
    assert not set(cfg.data.test) & {p[0] for p in train + val}  # test drives never used


def test_seed_makes_cpu_run_repeatable(data, tmp_path):
    runs = [fit(_cfg(**{"train.seed": s}), FAST, run_dir=tmp_path / f"r{i}", progress=False,
                verbose=False, max_steps=3) for i, s in enumerate((0, 0, 1))]
    assert runs[0].train_losses == runs[1].train_losses
    assert runs[0].val_losses == runs[1].val_losses
    assert runs[0].train_losses != runs[2].train_losses
    assert _states_equal(runs[0].model.state_dict(), runs[1].model.state_dict()) == 0.0


def _killed_after_epoch(monkeypatch, epoch: int):
    """Make training die (as if killed) right after it saved the checkpoint of ``epoch``."""
    import pco.training.train as train_module

    real = train_module.atomic_save

    def save_then_die(obj, path):
        real(obj, path)
        if path.name == "checkpoint.pt" and obj["epoch"] == epoch:
            raise KeyboardInterrupt

    monkeypatch.setattr(train_module, "atomic_save", save_then_die)


def test_resume_equals_uninterrupted(data, tmp_path, monkeypatch):
    # dropout stays on (p = 0.5): the restored RNG states decide the masks of epoch 2
    straight = fit(_cfg(**{"train.epochs": 2}), FAST, run_dir=tmp_path / "a", progress=False,
                   verbose=False)
    with monkeypatch.context() as m:
        _killed_after_epoch(m, 1)
        with pytest.raises(KeyboardInterrupt):
            fit(_cfg(**{"train.epochs": 2}), FAST, runs_dir=tmp_path / "runs", progress=False,
                verbose=False)
    killed = (tmp_path / "runs" / "latest").resolve()
    assert len(read_metrics(killed)) == 1
    assert torch.load(killed / "checkpoint.pt", weights_only=False)["optimizer"] is not None
    rc = cli(["--resume", "latest", "--runs-dir", str(tmp_path / "runs"), "--no-progress"])
    assert rc == 0
    a = torch.load(tmp_path / "a" / "checkpoint.pt", weights_only=False)
    b = torch.load(killed / "checkpoint.pt", weights_only=False)
    assert b["epoch"] == 2
    assert _states_equal(a["model"], b["model"]) <= 1e-6
    # a finished run keeps its weights, not the optimizer state (twice the weights on disk)
    assert a["optimizer"] is None and b["optimizer"] is None
    assert [r["train_loss"] for r in read_metrics(tmp_path / "a")] == pytest.approx(
        [r["train_loss"] for r in read_metrics(killed)], abs=1e-6)
    assert straight.history[-1]["lr"] == b["history"][-1]["lr"]


def test_resume_restores_the_learning_rate_schedule(data, tmp_path, monkeypatch):
    """The rate halves between epochs 2 and 3 (lr_step 2); killed after epoch 1, the resumed
    run must halve it at the same epoch: only the scheduler's own state knows when."""
    cfg = _cfg(**{"train.epochs": 3, "train.lr_step": 2})
    straight = fit(cfg, FAST, run_dir=tmp_path / "a", progress=False, verbose=False,
                   max_steps=2)
    with monkeypatch.context() as m:
        _killed_after_epoch(m, 1)
        with pytest.raises(KeyboardInterrupt):
            fit(cfg, FAST, run_dir=tmp_path / "b", progress=False, verbose=False, max_steps=2)
    resumed = fit(cfg, FAST, run_dir=tmp_path / "b", resume=True, progress=False,
                  verbose=False, max_steps=2)
    lrs = [h["lr"] for h in resumed.history]
    assert lrs == [h["lr"] for h in straight.history] == [cfg.train.lr, cfg.train.lr,
                                                          cfg.train.lr * cfg.train.lr_gamma]
    a = torch.load(tmp_path / "a" / "checkpoint.pt", weights_only=False)["model"]
    b = torch.load(tmp_path / "b" / "checkpoint.pt", weights_only=False)["model"]
    assert _states_equal(a, b) <= 1e-6


def test_every_epoch_is_shuffled_anew_from_seed_and_epoch(data, tmp_path, monkeypatch):
    """The sampler's order changes from epoch to epoch (set_epoch) and is exactly
    DistributedSampler(seed).set_epoch(e)'s: a resumed run sees the orders it would have."""
    import pco.training.train as train_module
    from torch.utils.data import DistributedSampler

    orders, real = [], train_module.train_one_epoch

    def recording(model, loader, *args, **kwargs):
        orders.append(list(loader.sampler))
        return real(model, loader, *args, **kwargs)

    monkeypatch.setattr(train_module, "train_one_epoch", recording)
    cfg = _cfg(**{"train.epochs": 3})
    run = fit(cfg, FAST, run_dir=tmp_path / "run", progress=False, verbose=False, max_steps=1)
    assert len(orders) == 3 and orders[0] != orders[1] != orders[2]
    train_ds, _ = make_datasets(cfg, FAST, run.split, 1, cfg.train.reverse_aug,
                                cfg.train.mirror_aug)
    for epoch, order in enumerate(orders):
        sampler = DistributedSampler(train_ds, num_replicas=1, rank=0, shuffle=True,
                                     seed=cfg.train.seed)
        sampler.set_epoch(epoch)
        assert order == list(sampler)


def test_a_finished_run_trains_further_with_fresh_adam_moments(data, tmp_path, capsys):
    run = fit(_cfg(**{"train.epochs": 1}), FAST, runs_dir=tmp_path, progress=False,
              verbose=False)
    assert cli(["--resume", "latest", "--runs-dir", str(tmp_path), "--epochs", "2",
                "--no-progress"]) == 0
    assert "without optimizer state; Adam restarts its moments" in capsys.readouterr().out
    assert [r["epoch"] for r in read_metrics(run.dir)] == [1, 2]


def test_resume_to_more_epochs_holds_where_the_models_recipe_sets_its_epochs(data, tmp_path):
    cfg = _cfg(**{"recipes": {FAST: {"epochs": 1}}})
    run = fit(cfg, FAST, runs_dir=tmp_path, progress=False, verbose=False)
    assert [r["epoch"] for r in read_metrics(run.dir)] == [1]
    assert cli(["--resume", "latest", "--runs-dir", str(tmp_path), "--epochs", "2",
                "--no-progress"]) == 0
    assert [r["epoch"] for r in read_metrics(run.dir)] == [1, 2]  # the recipe's 1 did not win


def test_a_run_killed_in_its_first_epoch_is_replaced_not_left_beside(data, tmp_path,
                                                                    monkeypatch):
    from pco.evaluation import experiments as ex
    import pco.training.train as train_module

    monkeypatch.setenv("PCO_HOME", str(tmp_path))  # runs/ and cache/ of its own
    cfg = _cfg(**{"data.synthetic_root": str(data)})  # the tiny drives already there
    real = train_module.train_one_epoch

    def killed(*args, **kwargs):
        raise KeyboardInterrupt  # in the first epoch: no checkpoint written yet

    with monkeypatch.context() as m:
        m.setattr(train_module, "train_one_epoch", killed)
        with pytest.raises(KeyboardInterrupt):
            ex.trained_run(cfg, FAST, verbose=False)
    [stale] = ex.stale_runs(cfg, FAST)
    assert not (stale / "checkpoint.pt").exists()
    assert train_module.train_one_epoch is real
    run = ex.trained_run(cfg, FAST, verbose=False)
    assert ex.stale_runs(cfg, FAST) == [] and ex.run_status(cfg, FAST) == (run, True)
    # one folder: the stale one was removed (the new one may reuse its name within a second)
    assert [p.name for p in cfg.runs_dir.glob(f"*-{FAST}")
            if p.is_dir() and not p.is_symlink()] == [run.name]


def test_without_validation_the_last_epoch_is_kept(data, tmp_path):
    """The paper's choice (val_fraction 0): the weights of the last epoch, whatever the loss."""
    cfg = _cfg(**{"train.epochs": 3, "train.val_fraction": 0.0})
    run = fit(cfg, FAST, run_dir=tmp_path / "run", progress=False, verbose=False)
    assert run.best_epoch == 3 and all(r["best"] for r in run.history)
    best = torch.load(tmp_path / "run" / "best.pt", weights_only=False)
    last = torch.load(tmp_path / "run" / "checkpoint.pt", weights_only=False)
    assert best["epoch"] == 3 and _states_equal(best["model"], last["model"]) == 0.0


def test_standardize_is_an_option(data, tmp_path):
    on = fit(_cfg(), FAST, run_dir=tmp_path / "on", progress=False, verbose=False, max_steps=1)
    off = fit(_cfg(**{"train.standardize": False}), FAST, run_dir=tmp_path / "off",
              progress=False, verbose=False, max_steps=1)
    assert 0.0 < on.model.input_mean.item() < 1.0 and 0.0 < on.model.input_std.item() < 1.0
    assert (off.model.input_mean.item(), off.model.input_std.item()) == (0.0, 1.0)


def test_atomic_checkpoint_survives_a_crash_mid_save(tmp_path, monkeypatch):
    path = tmp_path / "checkpoint.pt"
    atomic_save({"epoch": 1, "w": torch.arange(3.0)}, path)
    real_save = torch.save

    def crash(obj, f, *args, **kwargs):
        real_save({"epoch": "half"}, f)  # the temp file is written, then the process "dies"
        raise OSError("disk full")

    monkeypatch.setattr(torch, "save", crash)
    with pytest.raises(OSError, match="disk full"):
        atomic_save({"epoch": 2, "w": torch.zeros(3)}, path)
    monkeypatch.undo()
    old = torch.load(path)
    assert old["epoch"] == 1 and torch.equal(old["w"], torch.arange(3.0))
    assert [p.name for p in tmp_path.iterdir()] == ["checkpoint.pt"]  # no temp file left


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.slow
def test_ddp_two_processes_gloo_match_one_process(data, tmp_path):
    # dropout 0: two ranks draw other masks than one process for the same 8 samples
    sets = ["train.dropout=0", "train.lr=1e-4", "train.batch_size=8"]
    env = dict(os.environ, OMP_NUM_THREADS="1", GLOO_SOCKET_IFNAME="lo")
    cmd = [sys.executable, "-m", "torch.distributed.run", "--nnodes", "1",
           "--nproc-per-node", "2", "--master-addr", "127.0.0.1",
           "--master-port", str(_free_port()), "-m", "pco", "train", "--profile", "tiny",
           "--model", FAST, "--epochs", "1", "--max-steps", "1", "--no-progress",
           "--runs-dir", str(tmp_path / "ddp"), "--device", "cpu", "--set", *sets]
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=120,
                         cwd=Path(__file__).resolve().parents[1])
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-4000:]
    ddp_dir = (tmp_path / "ddp" / "latest").resolve()
    replicas = json.loads((ddp_dir / "replicas.json").read_text())
    assert replicas["world_size"] == 2 and replicas["max_abs_diff"] == 0.0  # ranks agree
    cfg = _cfg(**{k: parse_value(v) for k, v in (s.split("=") for s in sets)})
    single = fit(cfg, FAST, run_dir=tmp_path / "one", max_steps=1, progress=False,
                 verbose=False, device="cpu")
    ddp = torch.load(ddp_dir / "checkpoint.pt", weights_only=False)["model"]
    one = torch.load(tmp_path / "one" / "checkpoint.pt", weights_only=False)["model"]
    torch.manual_seed(cfg.train.seed)
    from pco.models import build

    from pco.training.train import build_options

    init = build(FAST, single.input_shape, **{**build_options(FAST, cfg), "dropout": 0.0}
                 ).state_dict()
    moved = torch.cat([(ddp[k].double() - init[k].double()).abs().flatten() for k in ddp])
    # the step moved the weights: Adam's first step is about +-lr for every weight with a gradient
    assert (moved > 0.5 * cfg.train.lr).double().mean().item() > 0.5
    # ... as one process on the global batch: only weights whose gradient sits at rounding
    # level (summed in another order) may differ
    diff = torch.cat([(ddp[k].double() - one[k].double()).abs().flatten() for k in ddp])
    assert (diff > 1e-6).double().mean().item() < 1e-3, (diff > 1e-6).double().mean().item()
    # the validation loss is the exact mean over both ranks' shares, not rank 0's share alone
    val_ddp = read_metrics(ddp_dir)[0]["val_loss"]
    assert val_ddp == pytest.approx(single.history[0]["val_loss"], rel=1e-4)


def test_kfold_partitions_sequences_and_blocks():
    many = {"00": 10, "01": 7, "02": 12, "03": 5}
    for lengths, k in ((many, 2), (many, 4), ({"00": 29}, 2), ({"00": 20, "01": 9}, 3)):
        folds = kfold_splits(lengths, k)
        assert len(folds) == k
        cover = {s: [0] * n for s, n in lengths.items()}
        for fold in folds:
            for s, a, b in fold.val:
                for i in range(a, b):
                    cover[s][i] += 1
            held = {(s, i) for s, a, b in fold.val for i in range(a, b)}
            seen = {(s, i) for s, a, b in fold.train for i in range(a, b)}
            assert not held & seen  # no sample both trained on and scored
            assert len(held) + len(seen) == sum(lengths.values())
        assert all(c == 1 for v in cover.values() for c in v)  # every sample held out once
    whole = kfold_splits(many, 2)  # >= k drives: folds of whole sequences
    assert all(b - a == many[s] for f in whole for s, a, b in f.val)
    with pytest.raises(SplitError, match="folds"):
        kfold_splits({"00": 3}, 4)


def test_tail_split_holds_out_the_end():
    split = tail_split({"00": 29, "05": 10}, 0.1)
    assert split.val == [("00", 26, 29), ("05", 9, 10)]
    assert split.train == [("00", 0, 26), ("05", 0, 9)]
    assert tail_split({"00": 29}, 0.0).val == []
    with pytest.raises(SplitError, match="val_fraction"):
        tail_split({"00": 2}, 0.9)


def test_a_split_piece_past_the_drive_end_is_refused(data):
    cfg = _cfg()
    seq = cfg.data.train[0]
    pairs = cfg.data.frames - 1  # tiny's drives: every pair of their scans
    inside = make_datasets(cfg, FAST, Split(train=[(seq, 0, pairs)]), 1, reverse_aug=False)[0]
    assert len(inside) == pairs
    with pytest.raises(SplitError, match=f"{seq} has {pairs} samples at frame skip 1, not {pairs + 1}"):
        make_datasets(cfg, FAST, Split(train=[(seq, 0, pairs + 1)]), 1, reverse_aug=False)


def test_skips_in_range_fill_in_speeds_and_add_none_faster(data):
    from pco.models import ENCODING
    from pco.training.dataset import build_cache

    build_cache(_cfg(), ENCODING[FAST], ["00", "04", "10"], progress=False)  # alone, too
    pieces = Split(train=[(seq, 0, 29) for seq in ("00", "04", "10")])  # tiny: 30 scans each
    every = make_datasets(_cfg(**{"train.skips": [1, 2]}), FAST, pieces, 1, reverse_aug=False)[0]
    in_range = make_datasets(_cfg(**{"train.skips": [1, 2], "train.skips_in_range": True}), FAST,
                             pieces, 1, reverse_aug=False)[0]
    pairs = in_range.dataset
    step = {s: pairs.distances(pairs.indices(s, 1)) for s in ("00", "04", "10")}
    double = {s: pairs.distances(pairs.indices(s, 2)) for s in ("00", "04", "10")}
    fastest = max(d.max() for d in step.values())  # 04's 1.44 m
    assert fastest == pytest.approx(1.44, abs=0.01) and len(every) == 29 * 3 + 28 * 3
    # 10 at 0.59 m/frame doubled (1.18 m) fits under 04's step; 00's and 04's doubles do not
    assert (double["10"] <= fastest).all() and (double["00"] > fastest).all()
    assert len(in_range) == 29 * 3 + 28
    np.testing.assert_array_equal(in_range.indices[29 * 3:], pairs.indices("10", 2))
    np.testing.assert_allclose(double["10"], np.linalg.norm(
        [pairs[int(i)][1][:3].numpy() for i in pairs.indices("10", 2)], axis=1), rtol=1e-6)


def test_cv_cli_on_tiny(data, tmp_path, capsys):
    rc = cli(["--profile", "tiny", "--model", FAST, "--cv", "2", "--epochs", "1",
              "--grid", "lr=1e-4,5e-4", "--max-steps", "2", "--runs-dir", str(tmp_path),
              "--no-progress"])
    assert rc == 0
    (cv_dir,) = [p for p in tmp_path.iterdir() if p.name.endswith("-cv2")]
    lines = [json.loads(x) for x in (cv_dir / "cv.jsonl").read_text().splitlines()]
    folds = [x for x in lines if "fold" in x]
    summaries = [x["summary"] for x in lines if "summary" in x]
    assert len(folds) == 4 and len(summaries) == 2
    assert {json.dumps(s["setting"]) for s in summaries} == {'{"train.lr": 0.0001}',
                                                            '{"train.lr": 0.0005}'}
    for s in summaries:
        assert s["mean"] == pytest.approx(sum(s["folds"]) / 2)
    best = lines[-1]["best"]
    assert best["mean"] == min(s["mean"] for s in summaries)
    assert "best setting" in capsys.readouterr().out


def test_grid_scored_also_on_more_held_out_drives(tmp_path, capsys):
    data = ["--set", f"data.synthetic_root={tmp_path / 'data'}", "data.sequences=[00,01,02]",
            "data.train=[00]", "data.val=[01]", "data.test=[]"]
    rc = cli(["--profile", "tiny", "--model", FAST, *data, "--grid", "lr=1e-4,5e-4",
              "--max-steps", "2", "--epochs", "1", "--also-on", "02", "--runs-dir",
              str(tmp_path / "runs"), "--no-progress"])
    assert rc == 0
    (folder,) = (tmp_path / "runs").glob("*-compare")
    lines = [json.loads(x) for x in (folder / "cv.jsonl").read_text().splitlines()]
    runs = [x for x in lines if "drives" in x]
    assert len(runs) == 2 and all(sorted(r["drives"]) == ["01", "02"] for r in runs)
    for r in runs:  # the mean of each drive's own t_rel, not the pooled validation
        assert r["t_rel_m"] == pytest.approx(np.mean(list(r["drives"].values())), abs=1e-5)
        assert r["drives"]["01"] != r["drives"]["02"]
    assert lines[-1]["best"]["t_rel_m"] == min(r["t_rel_m"] for r in runs)
    assert "held-out drives 01, 02" in (folder / "compare.md").read_text()
    capsys.readouterr()
    # a profile's own data.held_out is what the grid is scored on without --also-on
    assert cli(["--profile", "tiny", "--model", FAST, *data, "data.held_out=[02]", "--grid",
                "lr=1e-4", "--max-steps", "2", "--epochs", "1", "--runs-dir",
                str(tmp_path / "own"), "--no-progress"]) == 0
    (own,) = (tmp_path / "own").glob("*-compare")
    (run,) = [json.loads(x) for x in (own / "cv.jsonl").read_text().splitlines()
              if "drives" in x]
    assert list(run["drives"]) == ["01", "02"]
    assert run["drives"]["02"] == pytest.approx(runs[0]["drives"]["02"], abs=1e-5)  # same run
    capsys.readouterr()
    for extra, message in ((["--also-on", "00"], "not held out"),
                           (["--also-on", "02", "--cv", "2"], "without --cv")):
        assert cli(["--profile", "tiny", "--model", FAST, *data, "--grid", "lr=1e-4,5e-4",
                    *extra]) == 2
        assert message in capsys.readouterr().err


@pytest.mark.parametrize("argv, message", [
    (["--set", "train.lr=-1"], "train.lr must be positive"),
    (["--set", "train.epochs=two"], "train.epochs: expected a number"),
    (["--set", "train.nosuch=1"], "unknown setting 'nosuch'"),
    (["--cv", "2", "--grid", "nosuch=1,2"], "'nosuch' is not a train setting"),
    (["--resume", "/nonexistent/run"], "no run folder"),
])
def test_bad_values_give_one_clear_message(argv, message, capsys):
    assert cli(["--profile", "tiny", "--model", FAST, *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("pco train: ") and message in err


@pytest.mark.parametrize("model, argv, name", [
    ("deeppco", ["--set", "recipes.deeppco.batch_size=4", "--grid", "batch_size=2,4"],
     "batch_size"),
    ("deeppco_single_branch", ["--set", "recipes.deeppco_single_branch.lr=1e-3",
                               "train.lr=5e-4"], "lr"),
    ("deeppco_augmented", ["--set", "train.corruption_aug=[]"], "corruption_aug"),  # built in
])
def test_a_setting_the_recipe_sets_is_refused_not_silently_kept(model, argv, name, data,
                                                                 tmp_path, capsys):
    common = ["--max-steps", "1", "--epochs", "1", "--runs-dir", str(tmp_path), "--no-progress"]
    assert cli(["--profile", "tiny", "--model", model, *argv, *common]) == 2
    assert f"vary recipes.{model}.{name} instead" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())  # refused before any run
    value = {"batch_size": 2, "lr": 5e-4, "corruption_aug": []}[name]
    cfg = load_config("quick", {f"recipes.{model}.{name}": value})
    assert getattr(for_model(cfg, model).train, name) == value  # the way that is not refused


def test_batch_not_divisible_by_processes(monkeypatch):
    monkeypatch.setenv("WORLD_SIZE", "3")
    monkeypatch.setattr(torch.distributed, "is_initialized", lambda: True)  # no real group
    with pytest.raises(TrainError, match="batch_size=8 is not divisible by the 3 processes"):
        fit(_cfg(), FAST, run_dir=None, device="cpu")


@pytest.mark.parametrize("name", [n for n in names() if n != FAST])
def test_every_registered_model_trains(name, data, tmp_path):
    run = fit(_cfg(), name, run_dir=tmp_path, max_steps=1, checkpoints=False, progress=False,
              verbose=False)
    (record,) = run.history
    assert record["train_loss"] > 0 and torch.isfinite(torch.tensor(record["val_loss"]))
    if name == "deepvo":
        assert run.input_shape[0] >= 2  # trained on windows of consecutive pairs
    assert read_metrics(tmp_path)[0]["epoch"] == 1 and not list(tmp_path.glob("*.pt"))


def test_whole_held_out_drives_are_encoded_clean_only(monkeypatch):
    """The corrupted versions of notebook 08's augmented DeepPCO are mixed into its training
    pairs only: a whole held-out drive validates clean, and is encoded so only."""
    from pco.training import train as train_module
    from pco.training import training_data

    built = []
    monkeypatch.setattr("pco.data.ensure_dataset", lambda cfg, progress=None: None)
    monkeypatch.setattr("pco.training.dataset.build_cache", lambda cfg, enc, seqs, progress=None,
                        corruption=None: built.append((tuple(seqs), corruption and corruption.name)))
    cfg = for_model(load_config("tiny", {"data.sequences": ["00", "01", "04", "10"],
                                         "data.val": ["01"]}), "deeppco_augmented")
    monkeypatch.setattr(train_module, "training_sets", lambda *a: None)
    train_module._data(cfg, "deeppco_augmented", None, ["00"], None, None, False)
    kinds = list(cfg.train.corruption_aug)
    assert built == [(("00", "01"), None)] + [(("00",), c) for c in kinds]
    built.clear()
    training_data.prepare_data(cfg, "deeppco_augmented", ["00", "10"])  # no validation drive
    assert built == [(("00", "10"), None)] + [(("00", "10"), c) for c in kinds]


@pytest.mark.parametrize("decay", [0.0, 0.5])
def test_weight_decay_shrinks_weights_apart_from_the_gradient(decay):
    from pco.config.profile import TrainConfig
    from pco.training.train import _adam

    weight = torch.nn.Parameter(torch.full((4,), 4.0))
    t = TrainConfig(lr=0.1, weight_decay=decay)
    optimizer = _adam(torch.nn.ParameterList([weight]), t, torch.device("cpu"))
    weight.grad = torch.zeros_like(weight)  # no gradient: Adam leaves the weight where it is
    optimizer.step()
    assert isinstance(optimizer, torch.optim.AdamW if decay else torch.optim.Adam)
    # AdamW: w <- w (1 - lr * decay), decoupled from the moments (Loshchilov and Hutter)
    np.testing.assert_allclose(weight.detach().numpy(), 4.0 * (1 - 0.1 * decay), rtol=1e-6)


def test_a_negative_weight_decay_is_refused():
    from pco.config.profile import ConfigError

    with pytest.raises(ConfigError, match="train.weight_decay: at least 0, got -0.1"):
        load_config("tiny", {"train.weight_decay": -0.1})


def test_a_comparison_splits_the_training_styles_from_the_unseen_ones(monkeypatch):
    from pco.config.profile import load_config
    from pco.studies import crossval

    cfg = load_config("quick", {"data.unseen": ["30", "31"]})
    assert crossval._scored_drives(cfg, [])[1][-3:] == ["18", "30", "31"]  # scored by default
    monkeypatch.setattr("pco.studies.held_out.mean_motion_scores", lambda c, drives: {"drives": {
        "08": 0.2, "11": 0.4, "30": 0.5, "31": 0.3}})

    def run(setting, t08, t11, t30, t31, bias30, bias31):
        return {"setting": setting, "drives": {"08": t08, "11": t11, "30": t30, "31": t31},
                "bias": {"30": {"first_pct": bias30, "second_pct": -bias30},
                         "31": {"first_pct": bias31, "second_pct": 2.0}}}

    results = [run({}, 0.1, 0.2, 0.3, 0.1, 10.0, 4.0), run({}, 0.1, 0.2, 0.1, 0.1, -2.0, 0.0),
               run({"lr": 1}, 0.2, 0.4, 0.4, 0.4, 20.0, 20.0)]
    summary = [{"setting": {}}, {"setting": {"lr": 1}}]
    lines = crossval.style_split(cfg, summary, results, ["08", "11"], ["30", "31"])
    # training styles 0.15 against 0.3 (-50 %); unseen (0.2 + 0.1) / 2 = 0.15 against 0.4;
    # unseen biases, mean over the seeds: 30: 4 / -4, 31: 2 / 2 -> mean 3, all four within 5
    assert lines[-2] == "| profile | 0.1500 | -50.0 | 0.1500 | -62.5 | 3.0 | 4 of 4 |"
    # one seed: biases 20 / -20 and 20 / 2 -> mean abs 15.5, one within 5
    assert lines[-1] == "| lr=1 | 0.3000 | +0.0 | 0.4000 | +0.0 | 15.5 | 1 of 4 |"


def test_a_comparison_reports_each_runs_best_epoch_not_its_last(monkeypatch, tmp_path):
    """compare_on_validation scores a run at its best epoch (the one picked on validation)."""
    from types import SimpleNamespace

    from pco.studies import crossval

    root3 = 3 ** 0.5  # t_rel is the Euclidean RMSE over the three axes / sqrt(3)
    history = [{"val_t_rmse_m": 0.9 * root3, "val_r_rmse_deg": 0.9 * root3},
               {"val_t_rmse_m": 0.2 * root3, "val_r_rmse_deg": 0.5 * root3},  # the best
               {"val_t_rmse_m": 0.6 * root3, "val_r_rmse_deg": 0.7 * root3}]  # the last
    # no training: a run that says its history and best epoch, and a floor that reads no data
    monkeypatch.setattr("pco.training.train.fit", lambda *a, **k: SimpleNamespace(
        history=history, best_epoch=2, model=None))
    monkeypatch.setattr(crossval, "_floor", lambda cfg, drives=(): 1.0)
    out = crossval.compare_on_validation(load_config("tiny"), FAST, {}, [0],
                                         runs_dir=tmp_path, verbose=False)
    (line,) = out["results"]
    assert line["best_epoch"] == 2
    assert line["t_rel_m"] == pytest.approx(0.2) and line["r_rel_deg"] == pytest.approx(0.5)
    assert out["best"]["t_rel_m"] == pytest.approx(0.2)
    table = (out["dir"] / "compare.md").read_text()
    assert "| profile (best) | 0.2000 | 0.2000 | 0.5000 |" in table


def test_also_on_refuses_a_test_drive_and_takes_a_held_out_one():
    """--also-on never scores a comparison on a test drive (data.test), nor on a trained one."""
    from pco.studies import crossval
    from pco.config import ConfigError

    cfg = load_config("tiny", {"data.sequences": ["00", "01", "04", "10"], "data.val": ["01"]})
    assert "04" in cfg.data.test and "04" not in cfg.data.train  # refused as a test drive only
    with pytest.raises(ConfigError, match="--also-on 04: a drive trained on or a test drive"):
        crossval._scored_drives(cfg, ["04"])
    with pytest.raises(ConfigError, match="--also-on 00: a drive trained on"):
        crossval._scored_drives(cfg, ["00"])
    more, drives = crossval._scored_drives(cfg, ["02"])  # a drive nobody trains or tests on
    assert drives == ["01", "02"] and more.data.sequences == ["00", "01", "04", "10", "02"]


class _Pairs:
    """Stands in for PairDataset: 10 forward pairs per drive (x: the pair's index), their
    reversed copies after all forward ones when ``reverse_aug`` (as PairDataset holds them)."""

    def __init__(self, cfg, model, sequences, window, reverse_aug=False, corruption=None,
                 skips=(1,)):
        self.sequences, self.reverse_aug = list(sequences), reverse_aug

    def __len__(self):
        return 10 * len(self.sequences) * (2 if self.reverse_aug else 1)

    def indices(self, sequence, skip=1):
        start = 10 * self.sequences.index(sequence)
        return np.arange(start, start + 10)

    def __getitem__(self, i):
        return torch.full((2, 3), float(i)), torch.zeros(6)


def test_validation_pairs_are_never_reversed(monkeypatch):
    """Reverse augmentation doubles the training pairs and leaves validation as it is."""
    import pco.training.training_data as training_data

    monkeypatch.setattr(training_data, "_pairs", _Pairs)
    split = Split(train=[("00", 0, 10)], val=[("10", 2, 8)])
    train, val = make_datasets(load_config("tiny"), FAST, split, 1, reverse_aug=True)
    assert train.indices == list(range(10)) + list(range(10, 20))  # forward, then reversed
    assert not val.dataset.reverse_aug and val.indices == list(range(2, 8))


def test_validating_on_a_test_drive_is_refused_before_any_data_is_built(monkeypatch):
    """training_sets refuses a split whose validation holds a test drive (data.test)."""
    import pco.training.training_data as training_data

    monkeypatch.setattr(training_data, "_pairs", _Pairs)
    cfg = load_config("tiny")
    assert cfg.data.test == ["04", "10"] and cfg.data.train == ["00"]
    leak = Split(train=[("00", 0, 10)], val=[("04", 0, 10)])
    with pytest.raises(TrainError, match=r"validation on test sequence\(s\) 04 would pick"):
        training_data.training_sets(cfg, FAST, ["00"], split=leak)
    clean = Split(train=[("00", 0, 8)], val=[("00", 8, 10)])  # the tail of a training drive
    sets = training_data.training_sets(cfg, FAST, ["00"], split=clean)
    assert len(sets.train) == 32 and len(sets.val) == 2  # tiny reverses and mirrors: 8 x 4


def test_a_grid_parses_to_settings_each_checked_before_any_training():
    from pco.config import ConfigError
    from pco.studies import crossval

    assert [crossval.parse_value(v) for v in ("5e-4", "8", "1.5", "true", "[0.9,0.99]", "cosine")] == [
        5e-4, 8, 1.5, True, [0.9, 0.99], "cosine"]
    assert type(crossval.parse_value("8")) is int and type(crossval.parse_value("8.0")) is float
    assert crossval.parse_grid(["lr=1e-4,5e-4", "model.width=0.5,1"]) == {
        "train.lr": [1e-4, 5e-4], "model.width": [0.5, 1]}  # a bare name is a train setting
    for bad in ("lr", "lr="):
        with pytest.raises(ConfigError, match=f"--grid '{bad}': expected NAME=V1,V2"):
            crossval.parse_grid([bad])
    with pytest.raises(ConfigError, match=r"'nosuch' is not a train setting \(known: amp, "
                                          r"batch_size, betas, .*, yaw_aug\)$"):
        crossval.parse_grid(["nosuch=1,2"])
    assert crossval.settings({"a": [1, 2], "b": [3]}) == [{"a": 1, "b": 3}, {"a": 2, "b": 3}]
    assert crossval.settings({}) == [{}]  # the profile as it is
    cfg = load_config("tiny")
    out = crossval.with_overrides(cfg, {"train.lr": 0.01})
    assert out.train.lr == 0.01 and cfg.train.lr != 0.01  # a copy
    with pytest.raises(ConfigError, match="train.lr must be positive"):
        crossval.with_overrides(cfg, {"train.lr": -1.0})
    with pytest.raises(ConfigError, match="^override.train: unknown setting 'nosuch'"):
        crossval.with_overrides(cfg, {"train.nosuch": 1})
    quick = load_config("quick")
    with pytest.raises(ConfigError, match=(
            r"^train.batch_size, train.lr: profile 'quick' gives deeppco its own batch_size in its "
            r"recipe \(16\), which every run applies last; vary recipes.deeppco.batch_size "
            r"instead$")):
        crossval.refuse_shadowed(quick, "deeppco", ["train.lr", "train.batch_size", "model.width"])
    crossval.refuse_shadowed(quick, "deeppco", ["model.width", "train.k"])  # not in the recipe
    with pytest.raises(ConfigError, match="gives deeppco_augmented its own corruption_aug"):
        crossval.refuse_shadowed(load_config("tiny"), "deeppco_augmented", ["train.corruption_aug"])


def test_cross_validation_scores_every_setting_on_every_fold_and_keeps_the_lowest_mean(
        monkeypatch, tmp_path, capsys):
    """cross_validate with fit stubbed (a hand-made best validation loss per setting and
    fold): the data it prepares, the folds it trains, cv.jsonl, the summary and the winner."""
    from types import SimpleNamespace

    from pco.config import ConfigError
    from pco.studies import crossval

    loss = {(1e-4, 0): 0.5, (1e-4, 1): 0.3, (5e-4, 0): 0.2, (5e-4, 1): 0.4}
    seen, asked = [], []

    def fake_fit(cfg, model_name, run_dir, split, window, checkpoints, verbose, **kwargs):
        fold = 0 if split.val == [("00", 0, 10)] else 1  # tiny's one drive: two blocks
        seen.append((model_name, cfg.train.lr, fold, run_dir.relative_to(tmp_path).parts[1],
                     window, checkpoints, verbose, kwargs))
        return SimpleNamespace(best_val=loss[cfg.train.lr, fold], best_epoch=fold + 1)

    monkeypatch.setattr("pco.training.train.fit", fake_fit)
    monkeypatch.setattr("pco.training.distributed.setup", lambda device: asked.append(device))
    monkeypatch.setattr("pco.training.training_data.prepare_data",
                        lambda c, model, sequences, progress: asked.append(
                            (c.name, model, sequences, progress)))

    def sample_counts(c, model, sequences, window):
        asked.append((c.name, model, sequences, window))
        return {"00": 20}

    monkeypatch.setattr("pco.training.training_data.sample_counts", sample_counts)
    out = crossval.cross_validate(load_config("tiny"), "deepvo", 2, {"train.lr": [1e-4, 5e-4]},
                                  runs_dir=tmp_path, window=3, device="cpu", progress=False)
    assert asked == ["cpu", ("tiny", "deepvo", ["00"], False), ("tiny", "deepvo", ["00"], 3)]
    options = {"device": "cpu", "progress": False}  # passed on to fit, the window apart
    assert seen == [("deepvo", 1e-4, 0, "setting0-fold0", 3, False, False, options),
                    ("deepvo", 1e-4, 1, "setting0-fold1", 3, False, False, options),
                    ("deepvo", 5e-4, 0, "setting1-fold0", 3, False, False, options),
                    ("deepvo", 5e-4, 1, "setting1-fold1", 3, False, False, options)]
    assert out["dir"].parent == tmp_path and out["dir"].name.endswith("-deepvo-cv2")
    assert load_config(out["dir"] / "config.yaml").train.lr == load_config("tiny").train.lr
    first, second = out["results"]
    assert first == {"setting": {"train.lr": 1e-4}, "mean": pytest.approx(0.4),
                     "std": pytest.approx(0.1), "folds": [0.5, 0.3]}
    assert second["mean"] == pytest.approx(0.3) and out["best"] is second
    lines = [json.loads(x) for x in (out["dir"] / "cv.jsonl").read_text().splitlines()]
    assert lines[0] == {"setting": {"train.lr": 1e-4}, "fold": 0, "val_loss": 0.5,
                        "best_epoch": 1, "val_sequences": ["00"]}
    assert [list(x) for x in lines] == [["setting", "fold", "val_loss", "best_epoch",
                                         "val_sequences"]] * 2 + [["summary"]] + [
        ["setting", "fold", "val_loss", "best_epoch", "val_sequences"]] * 2 + [["summary"], ["best"]]
    assert lines[-1]["best"]["setting"] == {"train.lr": 5e-4}
    printed = capsys.readouterr().out.splitlines()
    assert printed[:4] == [f"setting {{'train.lr': {lr}}} fold {i}/2: val {v:.4f}"
                           for lr, i, v in ((0.0001, 1, 0.5), (0.0001, 2, 0.3),
                                            (0.0005, 1, 0.2), (0.0005, 2, 0.4))]
    assert printed[5] == f"2-fold cross-validation of deepvo ({out['dir'] / 'cv.jsonl'}):"
    assert printed[6:] == [f"  {json.dumps({'train.lr': 1e-4}):<40} val 0.4000 +- 0.1000",
                           f"  {json.dumps({'train.lr': 5e-4}):<40} val 0.3000 +- 0.1000  <- best"]
    crossval.cross_validate(load_config("tiny"), FAST, 2, runs_dir=tmp_path)  # the profile alone
    assert seen[-1][1] == load_config("tiny").train.lr and seen[-1][4] == 1  # a pair model
    printed = capsys.readouterr().out.splitlines()
    assert printed[0] == "setting profile fold 1/2: val 0.5000"
    assert printed[-1] == f"  {'profile':<40} val 0.4000 +- 0.1000  <- best"
    seen.clear()
    with pytest.raises(ConfigError, match="vary recipes.deeppco.lr instead"):
        crossval.cross_validate(load_config("quick"), "deeppco", 2, {"train.lr": [1e-4]},
                                runs_dir=tmp_path)
    assert seen == []  # refused before any training


def test_a_comparison_trains_each_setting_and_seed_and_tables_their_means(monkeypatch, tmp_path,
                                                                        capsys):
    """compare_on_validation over two settings and two seeds (fit stubbed): each run's seed
    and folder, the mean over the seeds, the winner and compare.md's table."""
    from types import SimpleNamespace

    from pco.config import ConfigError
    from pco.studies import crossval

    scores = {(1e-4, 0): (0.2, 0.5), (1e-4, 1): (0.4, 0.7), (5e-4, 0): (0.1, 0.9),
              (5e-4, 1): (0.2, 0.9)}
    seen = []

    def fake_fit(cfg, model_name, run_dir, checkpoints, verbose, **kwargs):
        t, r = scores[cfg.train.lr, cfg.train.seed]
        seen.append((model_name, run_dir.name, checkpoints, verbose, kwargs, cfg.train.k))
        return SimpleNamespace(history=[{"val_t_rmse_m": t * 3 ** 0.5,
                                         "val_r_rmse_deg": r * 3 ** 0.5}], best_epoch=1, model=None)

    monkeypatch.setattr("pco.training.train.fit", fake_fit)
    monkeypatch.setattr(crossval, "_floor", lambda cfg, drives=(): 1.0)
    out = crossval.compare_on_validation(load_config("tiny"), FAST,
                                         {"train.lr": [1e-4, 5e-4], "train.k": [50.0]}, [0, 1],
                                         runs_dir=tmp_path, device="cpu")
    assert seen == [(FAST, f"setting{s}-seed{seed}", False, False, {"device": "cpu"}, 50.0)
                    for s in (0, 1) for seed in (0, 1)]
    assert out["dir"].parent == tmp_path and out["dir"].name.endswith(f"-{FAST}-compare")
    assert load_config(out["dir"] / "config.yaml").name == "tiny"
    assert [(r["setting"]["train.lr"], r["seed"]) for r in out["results"]] == [
        (1e-4, 0), (1e-4, 1), (5e-4, 0), (5e-4, 1)]
    low, high = out["summary"]
    assert (low["runs"], low["t_rel_m"], low["r_rel_deg"]) == (2, pytest.approx(0.3),
                                                               pytest.approx(0.6))
    assert out["best"] is high and high["t_rel_m"] == pytest.approx(0.15)
    assert (out["dir"] / "compare.md").read_text().splitlines() == [
        f"# {FAST} on the validation tails of profile `tiny`", "",
        "t_rel at each run's best epoch (picked on the tails), pooled over the validation pairs; "
        "the mean-motion predictor (the training pairs' mean) scores 1.0000 m there.", "",
        "| setting | seed 0: t_rel (m) | seed 1: t_rel (m) | mean t_rel (m) | mean r_rel (deg) |",
        "|:--|--:|--:|--:|--:|",
        "| train.lr=0.0001, train.k=50.0 | 0.2000 | 0.4000 | 0.3000 | 0.6000 |",
        "| train.lr=0.0005, train.k=50.0 (best) | 0.1000 | 0.2000 | 0.1500 | 0.9000 |"]
    printed = capsys.readouterr().out
    assert printed.startswith('{"train.lr": 0.0001, "train.k": 50.0} seed 0: validation t_rel '
                              "0.2000 m, r_rel 0.5000 deg (epoch 1)\n")
    assert printed.endswith("\n\n" + (out["dir"] / "compare.md").read_text()
                            + f"\n(written to {out['dir'] / 'compare.md'})\n")
    lines = [json.loads(x) for x in (out["dir"] / "cv.jsonl").read_text().splitlines()]
    assert lines[:4] == out["results"] and lines[0]["t_rel_m"] == pytest.approx(0.2)
    assert lines[4:] == [{"best": {"setting": {"train.lr": 5e-4, "train.k": 50.0}, "runs": 2,
                                   "t_rel_m": pytest.approx(0.15),
                                   "r_rel_deg": pytest.approx(0.9)}}]
    with pytest.raises(ConfigError, match="comparing on validation needs data.val"):
        crossval.compare_on_validation(load_config("tiny", {"train.val_fraction": 0.0}), FAST,
                                       {}, [0], runs_dir=tmp_path)


def test_a_comparison_is_scored_on_the_profiles_held_out_drives_against_their_floor(monkeypatch):
    from pco.config import ConfigError
    from pco.studies import crossval

    quick = load_config("quick", {"data.unseen": ["30"]})
    same, drives = crossval._scored_drives(quick, [])
    assert same is quick and drives == [*quick.data.val, *quick.held_out, "30"]
    alone = load_config("quick", {"data.unseen": []})
    assert crossval._scored_drives(alone, [])[1] == [*quick.data.val, *quick.held_out]
    tiny = load_config("tiny")
    assert crossval._scored_drives(tiny, []) == (tiny, [])  # nothing held out: the tails
    whole = load_config("tiny", {"data.sequences": ["00", "01", "04", "10"], "data.val": ["01"]})
    assert crossval._scored_drives(whole, [])[1] == []  # data.val alone: pooled, as fit picks
    with pytest.raises(ConfigError, match="--also-on 01: scores whole drives beside data.val, "
                                          "which is empty"):
        crossval._scored_drives(tiny, ["1"])
    cfg = load_config("tiny", {"data.sequences": ["00", "01", "04", "10"], "data.val": ["01"]})
    with pytest.raises(ConfigError, match="--also-on 00, 04: a drive trained on or a test"):
        crossval._scored_drives(cfg, ["04", "00", "02"])
    more, drives = crossval._scored_drives(cfg, ["2", "01"])  # "2" is drive 02; 01 once
    assert drives == ["01", "02"] and more.data.sequences == ["00", "01", "04", "10", "02"]
    monkeypatch.setattr("pco.studies.held_out.mean_motion_scores",
                        lambda c, d: {"t_rel_m": float(len(d)) + len(c.data.val)})
    monkeypatch.setattr("pco.evaluation.experiments.mean_motion_validation",
                        lambda c: {"t_rel_m": 0.5 * len(c.data.val)})
    assert crossval._floor(cfg, ["01", "02"]) == 3.0 and crossval._floor(cfg) == 0.5


def test_a_comparison_on_the_profiles_held_out_drives_scores_each_runs_weights_there(
        monkeypatch, tmp_path, capsys):
    """With data.held_out and data.unseen, each run's best weights are scored on every drive
    whole (model_scores stubbed), and compare.md splits the training styles from the unseen."""
    from types import SimpleNamespace

    from pco.studies import crossval

    cfg = load_config("quick", {"data.held_out": ["11"], "data.unseen": ["30"]})
    monkeypatch.setattr("pco.training.train.fit", lambda *a, **k: SimpleNamespace(
        history=[{"val_t_rmse_m": 3 ** 0.5, "val_r_rmse_deg": 3 ** 0.5}], best_epoch=1,
        model="weights"))
    asked = []

    def model_scores(run_cfg, model, name, drives):
        asked.append((run_cfg.train.seed, model, name, drives))
        return {"t_rel_m": 0.25, "r_rel_deg": 0.5,
                "drives": {"08": 0.1, "09": 0.2, "11": 0.3, "30": 0.4},
                "bias": {"30": {"first_pct": 5.0, "second_pct": -5.4}}}

    monkeypatch.setattr("pco.studies.held_out.model_scores", model_scores)
    monkeypatch.setattr("pco.studies.held_out.mean_motion_scores", lambda c, drives: {
        "t_rel_m": 0.8, "drives": {"08": 0.2, "09": 0.2, "11": 0.2, "30": 0.5 * len(c.unseen)}})
    out = crossval.compare_on_validation(cfg, FAST, {}, [3], runs_dir=tmp_path)
    assert asked == [(3, "weights", FAST, ["08", "09", "11", "30"])]
    (line,) = out["results"]
    assert line["t_rel_m"] == 0.25 and line["drives"]["11"] == 0.3  # the drives', not the tails'
    assert out["summary"][0]["t_rel_m"] == 0.25
    # training styles 0.2 against 0.2; unseen 0.4 against 0.5; biases 5 and -5.4: mean 5.2,
    # one within 5 (5 itself is within)
    assert (out["dir"] / "compare.md").read_text().splitlines() == [
        f"# {FAST} on held-out drives 08, 09, 11, 30 of profile `quick`", "",
        "t_rel at each run's best epoch (picked on 08, 09), the mean over the drives of each "
        "drive's own; the mean-motion predictor (the training pairs' mean) scores 0.8000 m there.",
        "", "| setting | seed 3: t_rel (m) | mean t_rel (m) | mean r_rel (deg) |", "|:--|--:|--:|--:|",
        "| profile (best) | 0.2500 | 0.2500 | 0.5000 |", "",
        "The drives of the training styles and those of unseen styles apart (t_rel: the mean over "
        "a group's drives of each drive's own, the mean over the seeds; bias: the mean predicted "
        "forward step minus the true one, % of the true, per half of a drive):", "",
        "| setting | training styles: t_rel (m) | vs mean motion (%) | unseen styles: t_rel (m) | "
        "vs mean motion (%) | unseen: mean abs bias (%) | unseen halves within +-5 % |",
        "|:--|--:|--:|--:|--:|--:|--:|",
        "| profile | 0.2000 | +0.0 | 0.4000 | -20.0 | 5.2 | 1 of 2 |"]
    assert capsys.readouterr().out.startswith(
        "profile seed 3: 4 held-out drives t_rel 0.2500 m, r_rel 0.5000 deg (epoch 1)\n")
