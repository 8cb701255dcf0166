"""``python -m pco reproduce --profile tiny`` end to end: every table and figure, finite numbers."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pco.config.profile import PROJECT_ROOT

T_REL = "t_rel (m)"  # Table I's header of the reading compared with the paper
TABLES = ["table_i", "table_i_paper", "table_ii", "table_ii_paper", "table_iii", "table_iii_paper",
          "kitti_metric", "kitti_metric_paper", "table_ii_runs_translation_subnet",
          "table_ii_runs_flownet_subnet", "table_i_validation", "test_drive_halves", "drives",
          "claims"]
NOTEBOOKS = [f"{p.stem}" for p in sorted((PROJECT_ROOT / "notebooks").glob("0[1-8]-*.ipynb"))]


@pytest.fixture(scope="module")
def home(tmp_path_factory):
    """An empty PCO_HOME: the reproduction writes data, caches, runs and results only there."""
    return tmp_path_factory.mktemp("home")


@pytest.fixture(scope="module")
def plan(home):
    """The tiny plan as the reproduction makes it before writing anything (same PCO_HOME)."""
    import torch

    from pco.config.profile import load_config
    from pco.report.plan import make_plan

    saved = os.environ.get("PCO_HOME")
    os.environ["PCO_HOME"] = str(home)
    try:
        return make_plan(load_config("tiny"), torch.device("cpu"))
    finally:
        os.environ.pop("PCO_HOME") if saved is None else os.environ.update(PCO_HOME=saved)


@pytest.fixture(scope="module")
def results(home, plan):
    proc = subprocess.run([sys.executable, "-m", "pco", "reproduce", "--profile", "tiny"],
                          capture_output=True, text=True, cwd=PROJECT_ROOT,
                          env={**os.environ, "PCO_HOME": str(home)})
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return home / "results" / "latest", proc.stdout


def _bytes(folder: Path) -> int:
    return sum(f.stat().st_size for f in folder.rglob("*") if f.is_file() and not f.is_symlink())


def test_every_step_is_reported(results):
    _, stdout = results
    steps = ("[1/8] data", "[2/8] encoded caches", "[3/8] training", "[4/8] evaluation",
             "[5/8] beyond the paper", "[6/8] tables and figures", "[7/8] notebooks",
             "[8/8] REPORT.md")
    for step in steps:
        assert step in stdout
    # the first screen comes before any step: device, disk, the plan and its estimate
    first = stdout[:stdout.index(steps[0])]
    for line in ("device: CPU", "disk: ", " free at ", "trainings not finished yet", "deeppco"):
        assert line in first
    assert "no terminal to ask" not in first  # tiny is short and small: nothing to ask


def test_the_disk_estimate_is_within_30_percent_of_what_tiny_writes(results, home, plan):
    written = {part: _bytes(home / folder) for part, folder in
               (("data", "data"), ("caches", "cache"), ("runs", "runs"))}
    for part, size in written.items():
        assert plan.disk[part] == pytest.approx(size, rel=0.3), (part, plan.disk, written)
    total = sum(written.values()) + _bytes(home / "results")
    assert plan.bytes == pytest.approx(total, rel=0.3), (plan.disk, written)


def test_too_little_disk_stops_before_anything_is_written(tmp_path, monkeypatch):
    from pco.report import plan as plan_module
    from pco.report import reproduce
    from pco.report.plan import PlanError

    monkeypatch.setenv("PCO_HOME", str(tmp_path))
    monkeypatch.setattr(plan_module, "free_space", lambda path: (10 * 2**20, tmp_path))
    with pytest.raises(PlanError, match=r"not enough disk at .*: this reproduction writes about "
                                         r".* MB \(data .*\), 10.0 MB is free"):
        reproduce("tiny")
    assert list(tmp_path.iterdir()) == []


def test_dry_run_prints_the_plan_and_writes_nothing(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "pco", "reproduce", "--profile", "tiny",
                           "--dry-run"], capture_output=True, text=True, cwd=PROJECT_ROOT,
                          env={**os.environ, "PCO_HOME": str(tmp_path)})
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "--dry-run: nothing trained, nothing written" in proc.stdout
    for model in ("deeppco", "two_stream", "resnet18", "deepvo", "pointnet", "pointgrid",
                  "deeppco_single_branch"):
        assert f"\n{model} " in proc.stdout
    assert "scans to simulate" in proc.stdout
    assert list(tmp_path.iterdir()) == []


def test_the_estimate_counts_only_the_trainings_not_finished_yet(plan, results, home,
                                                                 monkeypatch):
    """Before the run every training is to do and costs epochs x samples / samples-per-s;
    after it, the same plan reuses all of them and estimates nothing."""
    import torch

    from pco.config.profile import for_model
    from pco.report.plan import make_plan, planned_runs, training_samples

    monkeypatch.setenv("PCO_HOME", str(home))  # the reproduction's own data and runs
    cfg = plan.cfg
    assert [(t.model, t.seed) for t in plan.trainings] == planned_runs(cfg)
    assert {t.status for t in plan.trainings} == {"train"}
    for t in plan.trainings:  # the arithmetic of the estimate: tests/test_plan.py
        assert t.samples == training_samples(cfg, t.model) and t.samples_per_s > 0
        assert t.epochs == for_model(cfg, t.model).train.epochs
    assert plan.seconds > 0
    again = make_plan(cfg, torch.device("cpu"))
    assert {t.status for t in again.trainings} == {"reuse"} and again.seconds == 0.0
    assert again.disk["data"] == again.disk["caches"] == again.disk["runs"] == 0
    # every KISS-ICP run of the evaluation and the studies is found where they keep it
    assert again.other["data"] == again.other["caches"] == again.other["KISS-ICP"] == 0
    assert plan.other["KISS-ICP"] > 0 and again.other["notebooks"] > 0


@pytest.mark.parametrize("model", ["deeppco", "two_stream", "deepvo", "pointnet"])
@pytest.mark.parametrize("recipe", [{}, {"reverse_aug": False}, {"val_fraction": 0.3},
                                    {"skips": [1, 3], "val_fraction": 0.3}])
def test_training_samples_from_frame_counts_equal_the_training_set(tiny_root, model, recipe):
    """The plan counts an epoch's samples without a cache: exactly what training iterates."""
    from pco.config.profile import for_model, load_config
    from pco.report.plan import training_samples
    from pco.training.training_data import prepare_data, training_sets

    cfg = load_config("tiny", {"recipes": {model: recipe}} if recipe else None)
    mcfg = for_model(cfg, model)
    prepare_data(mcfg, model, mcfg.data.train)
    sets = training_sets(mcfg, model, mcfg.data.train)
    assert training_samples(cfg, model) == len(sets.train)
    if recipe.get("skips"):  # no frame-skip pair reaches into the validation tail
        (seq, a, b), = sets.split.train
        (_, va, vb), = sets.split.val
        assert b == va
        subset = sets.train
        while not hasattr(subset, "indices"):  # Mirrored(Subset(PairDataset))
            subset = subset.dataset
        ds = subset.dataset
        items = ds._items[np.asarray(subset.indices) % len(ds._items)]
        window = sets.window
        last_scan = items[:, 1] + window * items[:, 2]
        assert last_scan.max() <= b - 1 + window  # the piece's last scan at most
        if window == 1:  # and every pair that fits is taken
            assert last_scan.max() == b
        assert set(items[:, 2]) == set(recipe["skips"])


@pytest.mark.parametrize("name", TABLES)
def test_tables_exist_with_finite_numbers(results, name):
    folder, _ = results
    df = pd.read_csv(folder / "tables" / f"{name}.csv", index_col=0)
    assert (folder / "tables" / f"{name}.md").stat().st_size > 0
    values = df.select_dtypes("number").to_numpy()
    assert values.size and np.isfinite(values).all(), f"{name}:\n{df}"


def test_table_i_holds_every_model_and_units(results):
    folder, _ = results
    df = pd.read_csv(folder / "tables" / "table_i.csv", index_col=0)
    assert {"DeepPCO", "Two-stream", "ResNet18", "DeepVO", "PointNet", "PointGrid"} <= set(df.index)
    from pco.results.tables import COLLAPSED

    # every number carries its unit; the one text column says which rows collapsed
    assert all(("(m)" in c) or ("(deg)" in c) for c in df.columns if c != COLLAPSED)
    assert df[COLLAPSED].loc["Mean motion (training mean)"] == "-"
    assert all(f == "no" or f.startswith("collapsed on ") for f in
               df[COLLAPSED].drop("Mean motion (training mean)"))


def test_figures_notebooks_report(results):
    folder, _ = results
    figures = sorted((folder / "figures").glob("*.png"))
    for seq in ("04", "10"):
        assert folder / "figures" / f"trajectory_{seq}.png" in figures
        assert folder / "figures" / f"per_frame_error_{seq}.png" in figures
    assert all(p.stat().st_size > 10_000 for p in figures)  # a drawn PNG, not an empty canvas
    for nb in NOTEBOOKS:
        assert (folder / "notebooks" / f"{nb}.ipynb").is_file()
        assert (folder / "notebooks" / f"{nb}.html").stat().st_size > 0
    report = (folder / "REPORT.md").read_text()
    assert "Table I" in report and "KISS-ICP" in report and "nan" not in report.lower()
    for section in ("Table I on the validation tails", "How the test drives differ",
                    "What each model was trained with", "The paper's three claims"):
        assert section in report, section
    claims = pd.read_csv(folder / "tables" / "claims.csv", dtype={"drive": str})
    assert len(claims) == 3 * 2 * 2  # claims x test drives x (t_rel, r_rel)
    assert set(claims.verdict) <= {"holds", "does not hold", "cannot tell"}
    assert report.count("- Claim ") == 3
    assert (folder / "config.yaml").is_file()


def test_the_beyond_the_paper_studies_are_in_the_report(results):
    from pco.config.profile import load_config
    from pco.data.corruptions import LEVELS
    from pco.studies.learned_prior import METHODS

    folder, _ = results
    cfg = load_config("tiny")
    prior = pd.read_csv(folder / "tables" / "prior.csv")
    drives = len(cfg.prior.sequences) * len(cfg.prior.skips) + len(cfg.prior.scenarios)
    assert len(prior) == drives * len(METHODS)
    assert np.isfinite(prior[["t_rel_m", "t_err_pct", "failures", "fps"]].to_numpy()).all()
    # with every scan kept, KISS-ICP is the better odometry: the guided run's rows are its own
    one = prior[prior.skip == 1].groupby("method").t_err_pct.mean()
    assert one["kiss-icp"] < one["deeppco"]
    robust = pd.read_csv(folder / "tables" / "robustness.csv")
    levels = sum(len(getattr(cfg.robustness, k)) for k in LEVELS) + len(LEVELS)  # + clean each
    assert len(robust) == 3 * levels * len(cfg.robustness.sequences)
    assert np.isfinite(robust.t_rel_m).all() and set(robust.kind) == set(LEVELS)
    figures = {p.name for p in (folder / "figures" / "beyond").glob("*.png")}
    assert {"prior_trajectories.png", *(f"corruption_{k}.png" for k in LEVELS),
            *(f"error_vs_skip_{s}.png" for s in cfg.prior.sequences)} <= figures
    report = (folder / "REPORT.md").read_text()
    assert "## Beyond the paper" in report and "KISS-ICP with its constant-velocity" in report


def _tiny_in(home, monkeypatch):
    from pco.config.profile import load_config

    monkeypatch.setenv("PCO_HOME", str(home))  # the reproduction's own runs and data
    return load_config("tiny")


def test_table_i_rows_come_from_their_own_runs(results, home, monkeypatch):
    """Each Table I row is its model's run; DeepPCO's row equals predicting with its weights."""
    from pco.config.profile import for_model
    from pco.data.kitti import KittiOdometry
    from pco.evaluation import experiments as ex
    from pco.evaluation.metrics import relative_rmse
    from pco.geometry import relative_poses, to_6dof
    from pco.results.paper import DISPLAY
    from pco.training.runs import load_model

    folder, _ = results
    cfg = _tiny_in(home, monkeypatch)
    df = pd.read_csv(folder / "tables" / "table_i.csv", index_col=0)
    for model in ex.TABLE_I_MODELS:
        mcfg = for_model(cfg, model)
        run, done = ex.run_status(cfg, model)
        assert done, model
        for seq in cfg.data.test:
            cached = ex.evaluate_run(mcfg, model, run)[seq]
            assert df.loc[DISPLAY[model], f"{seq}: {T_REL}"] == pytest.approx(cached["t_rel_m"])
            assert df.loc[DISPLAY[model], f"{seq}: r_rel (deg)"] == pytest.approx(cached["r_rel_deg"])
    run, _ = ex.run_status(cfg, "deeppco")
    for seq in cfg.data.test:  # no cache: the weights, the scans, Table I's formula
        pred = ex.predict_sequence(load_model(run), cfg, "deeppco", seq)
        truth = to_6dof(relative_poses(KittiOdometry(cfg.data_root, seq).poses))
        assert df.loc["DeepPCO", f"{seq}: {T_REL}"] == pytest.approx(
            relative_rmse(truth, pred)["t_rel_m"], rel=1e-6)
    rows = df.select_dtypes("number").loc[
        [DISPLAY[m] for m in ex.TABLE_I_MODELS] + [DISPLAY["mean_motion"]]].to_numpy()
    assert len({tuple(r) for r in rows.round(10)}) == len(rows), "two rows hold the same numbers"


def test_table_ii_rows_are_the_deeppco_heads(results, home, monkeypatch):
    from pco.config.profile import for_model
    from pco.evaluation import experiments as ex
    from pco.results.paper import DISPLAY

    folder, _ = results
    cfg = _tiny_in(home, monkeypatch)
    df = pd.read_csv(folder / "tables" / "table_ii.csv", index_col=0)
    for head in ex.TABLE_II_MODELS:
        per_seed = []
        for seed in cfg.train.seeds:
            scfg = for_model(ex._with_seed(cfg, seed), "deeppco")
            run, done = ex.run_status(cfg, "deeppco", seed)
            assert done, (head, seed)
            per_seed.append(ex.evaluate_run(scfg, head, run))
        for seq in cfg.data.test:
            for metric, column in (("t_rel_m", "t_rel (m)"), ("r_rel_deg", "r_rel (deg)")):
                mean = np.mean([r[seq][metric] for r in per_seed])
                assert df.loc[DISPLAY[head], f"{seq}: {column}"] == pytest.approx(mean)


def test_a_run_is_scored_on_each_held_out_drive_whole_as_on_a_test_drive(results, home,
                                                                         monkeypatch):
    """``pco.studies.held_out`` on the tiny DeepPCO run, its test drives taken as held-out ones: each
    drive's t_rel is the test evaluation's there, Table II's heads score their own output, and
    the cache answers only for the same drives."""
    from pco.config.profile import load_config
    from pco.evaluation import experiments as ex
    from pco.studies.held_out import UNSEEN, evaluate_held_out

    cfg = _tiny_in(home, monkeypatch)
    held = load_config("tiny", {"data.val": ["04"], "data.held_out": ["10"], "data.test": []})
    run, done = ex.run_status(cfg, "deeppco", cfg.train.seed)
    assert done
    for model in ("deeppco", "translation_subnet"):
        scores, tested = evaluate_held_out(held, model, run), ex.evaluate_run(cfg, model, run)
        assert list(scores["drives"]) == ["04", "10"]
        for seq in ("04", "10"):
            assert scores["drives"][seq] == pytest.approx(tested[seq]["t_rel_m"], abs=1e-5)
        assert scores["t_rel_m"] == pytest.approx(np.mean([tested[s]["t_rel_m"] for s in
                                                           ("04", "10")]))
        assert scores["r_rel_deg"] == pytest.approx(np.mean([tested[s]["r_rel_deg"] for s in
                                                             ("04", "10")]))
    assert (run / "eval-held_out.json").is_file() and (run / "eval-held_out-translation_subnet.json"
                                                       ).is_file()
    assert evaluate_held_out(held, "translation_subnet", run) != evaluate_held_out(held, "deeppco",
                                                                                   run)
    swapped = load_config("tiny", {"data.val": ["10"], "data.held_out": ["04"], "data.test": []})
    assert list(evaluate_held_out(swapped, "deeppco", run)["drives"]) == ["10", "04"]
    # each drive's speed bias is that of the test evaluation's trajectory, half by half
    from pco.evaluation.metrics import forward_bias
    from pco.geometry import relative_poses, to_6dof

    scores, tested = evaluate_held_out(held, "deeppco", run), ex.evaluate_run(cfg, "deeppco", run)
    for seq in ("04", "10"):
        bias = forward_bias(ex.relative_targets(cfg, seq),
                            to_6dof(relative_poses(tested[seq]["poses"])))
        for key in ("first_m", "first_pct", "second_m", "second_pct"):
            assert scores["bias"][seq][key] == pytest.approx(bias[key], abs=1e-4)
    # the unseen styles' scores: their own drives and their own cache file
    monkeypatch.setattr(type(held), "unseen", property(lambda c: ["10"]))
    unseen = evaluate_held_out(held, "deeppco", run, key=UNSEEN)
    assert list(unseen["drives"]) == ["10"] and (run / "eval-unseen.json").is_file()
    assert unseen["drives"]["10"] == scores["drives"]["10"]


def test_held_out_scores_are_reused_only_while_newer_than_the_weights_and_the_data(
        tmp_path, monkeypatch):
    """``evaluate_held_out``'s cache answers only while it is newer than the run's weights and
    the data; a stale one is scored again and rewritten (hand-made run folder, no model)."""
    import json

    from pco.studies import held_out
    from pco.config import load_config

    cfg = load_config("tiny", {"data.val": ["04"], "data.held_out": ["10"], "data.test": []})
    run = tmp_path / "run"
    run.mkdir()
    (run / "run.json").write_text(json.dumps({"model": "deeppco"}))
    (run / "best.pt").write_bytes(b"")
    os.utime(run / "best.pt", (2000, 2000))
    data_time = {"t": 1000.0}  # when the scans were written
    monkeypatch.setattr("pco.evaluation.predictions.data_mtime", lambda c, seqs: data_time["t"])
    fresh = {"t_rel_m": 0.1, "drives": {"04": 0.1, "10": 0.1}, "drives_r": {}, "bias": {}}
    monkeypatch.setattr(held_out, "scores_of", lambda c, seqs, predict: fresh)  # scoring anew
    stale = {"t_rel_m": 9.0, "drives": {"04": 9.0, "10": 9.0}, "drives_r": {}, "bias": {}}
    cached = run / "eval-held_out.json"

    def cache_at(stamp):
        cached.write_text(json.dumps(stale))
        os.utime(cached, (stamp, stamp))

    cache_at(3000)  # newer than the weights (2000) and the data (1000): reused
    assert held_out.evaluate_held_out(cfg, "deeppco", run) == stale
    cache_at(1500)  # older than the weights: scored again and written
    assert held_out.evaluate_held_out(cfg, "deeppco", run) == fresh
    assert json.loads(cached.read_text()) == fresh
    cache_at(3000)
    data_time["t"] = 4000.0  # the data regenerated after the cache: scored again
    assert held_out.evaluate_held_out(cfg, "deeppco", run) == fresh


def _forward(*steps):
    """(N, 6) relative poses that move only along x, m per pair."""
    y = np.zeros((len(steps), 6))
    y[:, 0] = steps
    return y


#: hand-made drives: 08 and 09 at the training pairs' 1 m a pair, 12 at 2 m, 30 speeding up
DRIVES = {"08": _forward(1, 1, 1, 1), "09": _forward(1, 1, 1, 1), "12": _forward(2, 2, 2, 2),
          "30": _forward(1, 1, 3, 3)}


def test_held_out_scores_are_each_drives_own_and_their_mean(monkeypatch):
    """pco.studies.held_out on hand-made drives (no data, no model): each drive's t_rel, r_rel
    and speed bias per half, their means, and the mean-motion predictor of the training pairs."""
    from pco.config import load_config
    from pco.studies import held_out

    def relative_targets(c, s):
        assert c.name == "quick"  # the profile's own drives
        return DRIVES[s]

    monkeypatch.setattr("pco.evaluation.experiments.relative_targets", relative_targets)
    monkeypatch.setattr("pco.evaluation.experiments.training_targets",
                        lambda c: _forward(1, 1) * len(c.data.val) / 2)  # quick: 1 m a pair
    quick = load_config("quick")
    assert held_out.drives(quick) == ["08", "09", "11", "12", "13", "14", "16", "17", "18"]
    cfg = load_config("quick", {"data.held_out": ["12"]})
    # the training pairs' mean, 1 m a pair: exact on 08 and 09, 1 m short on 12 (t_rel pools
    # the three axes: 1 / sqrt(3)), the drives data.val first, then data.held_out
    floor = held_out.mean_motion_scores(cfg)
    assert floor["drives"] == {"08": 0.0, "09": 0.0, "12": 0.57735}
    assert floor["t_rel_m"] == pytest.approx(3 ** -0.5 / 3) and floor["r_rel_deg"] == 0.0
    assert floor["drives_r"] == {"08": 0.0, "09": 0.0, "12": 0.0}
    assert floor["bias"]["12"] == {"first_m": -1.0, "first_pct": -50.0, "second_m": -1.0,
                                   "second_pct": -50.0}
    assert list(held_out.mean_motion_scores(cfg, ["30"])["drives"]) == ["30"]
    # a model predicting half of each step, its head passed on
    heads = []

    def predict_sequence(model, c, name, s, head=None):
        heads.append((model, c.name, name, head))
        return DRIVES[s] / 2

    monkeypatch.setattr("pco.evaluation.predictions.predict_sequence", predict_sequence)
    half = held_out.model_scores(cfg, "weights", "deeppco", ["08", "30"], head=1)
    assert heads == [("weights", "quick", "deeppco", 1)] * 2
    # 08: 0.5 m short a pair: 0.5 / sqrt(3); 30: 0.5, 0.5, 1.5, 1.5 short: sqrt(1.25 / 3)
    assert half["drives"] == {"08": 0.28868, "30": 0.6455}
    assert half["t_rel_m"] == pytest.approx((0.5 / 3 ** 0.5 + (1.25 / 3) ** 0.5) / 2)
    assert half["bias"]["30"] == {"first_m": -0.5, "first_pct": -50.0, "second_m": -1.5,
                                  "second_pct": -50.0}
    # the summary rounds each drive's numbers, not the means; a drive without a bias, no bias
    each = {"08": {"t_rel_m": 0.123456789, "r_rel_deg": 0.987654321,
                   "bias": {"first_pct": 1.234567, "second_pct": -2.0}},
            "12": {"t_rel_m": 0.3, "r_rel_deg": 0.5, "bias": {"first_pct": 0.0, "second_pct": 0.0}}}
    out = held_out.summary(each)
    assert out["drives"] == {"08": 0.12346, "12": 0.3} and out["drives_r"]["08"] == 0.98765
    assert out["bias"]["08"] == {"first_pct": 1.23457, "second_pct": -2.0}
    assert out["t_rel_m"] == pytest.approx((0.123456789 + 0.3) / 2)
    assert out["r_rel_deg"] == pytest.approx((0.987654321 + 0.5) / 2)
    del each["12"]["bias"]
    assert "bias" not in held_out.summary(each)


def test_a_run_is_scored_per_head_per_drive_set_and_cached_apart(tmp_path, monkeypatch):
    """evaluate_held_out: a sub-network's name on a DeepPCO run scores that head into its own
    cache file, a run trained alone its whole output; the unseen drives apart; a cache for
    other drives, or without the bias or the r_rel per drive, is scored again."""
    import json

    from pco.config import load_config
    from pco.studies import held_out

    monkeypatch.setattr("pco.evaluation.experiments.relative_targets",
                        lambda c, s: DRIVES[s] * len(c.data.val) / 2)  # quick: as they are
    data_asked = []

    def data_mtime(c, sequences):
        data_asked.append((c.name, sequences))
        return 0.0

    monkeypatch.setattr("pco.evaluation.predictions.data_mtime", data_mtime)
    asked = []

    def run_prediction(c, run_dir, trained, s, head):
        assert c.name == "quick" and run_dir.parent == tmp_path
        asked.append((trained, s, head))
        return DRIVES[s]

    monkeypatch.setattr("pco.evaluation.predictions.run_prediction", run_prediction)

    def run_folder(name, meta):
        run = tmp_path / name
        run.mkdir()
        (run / "run.json").write_text(json.dumps(meta))
        (run / "best.pt").write_bytes(b"")
        os.utime(run / "best.pt", (1000, 1000))
        return run

    cfg = load_config("quick", {"data.held_out": ["12"], "data.unseen": ["30"]})
    joint = run_folder("deeppco", {"model": "deeppco"})
    scores = held_out.evaluate_held_out(cfg, "flownet_subnet", joint)
    assert asked == [("deeppco", s, 1) for s in ("08", "09", "12")]  # the FlowNet head
    assert scores["t_rel_m"] == 0.0 and list(scores["drives"]) == ["08", "09", "12"]
    assert json.loads((joint / "eval-held_out-flownet_subnet.json").read_text()) == scores
    assert data_asked == [("quick", ["08", "09", "12"])]  # the scans of the drives scored
    asked.clear()
    os.utime(joint / "eval-held_out-flownet_subnet.json", (1000, 1000))  # as old as the weights
    assert held_out.evaluate_held_out(cfg, "flownet_subnet", joint) == scores and not asked
    unseen = held_out.evaluate_held_out(cfg, "deeppco", joint, key=held_out.UNSEEN)
    assert asked == [("deeppco", "30", None)] and list(unseen["drives"]) == ["30"]
    assert (joint / "eval-unseen.json").is_file()
    asked.clear()
    fewer = load_config("quick", {"data.held_out": []})  # the cache holds 12 too: not these
    assert list(held_out.evaluate_held_out(fewer, "flownet_subnet", joint)["drives"]) == ["08", "09"]
    assert asked == [("deeppco", "08", 1), ("deeppco", "09", 1)]
    for missing in ("bias", "drives_r", "drives"):  # written by an older pco
        cached = joint / "eval-held_out-flownet_subnet.json"
        cached.write_text(json.dumps({k: v for k, v in scores.items() if k != missing}))
        asked.clear()
        assert held_out.evaluate_held_out(cfg, "flownet_subnet", joint) == scores and asked
    alone = run_folder("alone", {"model": "translation_subnet"})
    asked.clear()
    held_out.evaluate_held_out(cfg, "translation_subnet", alone)
    assert asked == [("translation_subnet", s, None) for s in ("08", "09", "12")]
    assert (alone / "eval-held_out.json").is_file()
    unnamed = run_folder("unnamed", {})  # a run.json without its model: the name asked
    asked.clear()
    held_out.evaluate_held_out(cfg, "two_stream", unnamed)
    assert asked[0] == ("two_stream", "08", None)


def test_table_iii_is_the_single_branch_seeds_against_table_iis_runs(results, home,
                                                                    monkeypatch):
    from pco.evaluation import experiments as ex

    folder, _ = results
    cfg = _tiny_in(home, monkeypatch)
    df = pd.read_csv(folder / "tables" / "table_iii.csv", index_col=0)
    n = len(cfg.train.seeds)
    single = f"Single branch FC, mean of {n} seeds"
    two = f"Two branches FC (Table II's runs), mean of {n} seeds"
    assert list(df.index) == [single, two]
    table_ii = pd.read_csv(folder / "tables" / "table_ii.csv", index_col=0)
    runs = []
    for seed in cfg.train.seeds:
        run, done = ex.run_status(cfg, "deeppco_single_branch", seed)
        assert done, seed  # one single-branch training per seed
        runs.append(ex.evaluate_run(ex._with_seed(cfg, seed), "deeppco_single_branch", run))
    for seq in cfg.data.test:
        assert df.loc[single, f"{seq}: t_rel (m)"] == pytest.approx(
            np.mean([r[seq]["t_rel_m"] for r in runs]))
        assert df.loc[two, f"{seq}: t_rel (m)"] == pytest.approx(
            table_ii.loc["Translation sub-network only", f"{seq}: t_rel (m)"])
        assert df.loc[two, f"{seq}: r_rel (deg)"] == pytest.approx(
            table_ii.loc["FlowNet orientation sub-network only", f"{seq}: r_rel (deg)"])
    report = (folder / "REPORT.md").read_text()
    assert f"## Table III: single-branch vs two-branch heads ({n} seeds each)" in report
    assert "Read from the two heads of the" in report and "exactly as if alone" not in report


def test_report_numbers_are_the_csv_numbers(results):
    folder, _ = results
    report = (folder / "REPORT.md").read_text()
    for name in ("table_i", "table_i_validation", "kitti_metric", "table_ii", "table_iii"):
        df = pd.read_csv(folder / "tables" / f"{name}.csv", index_col=0)
        for value in df.select_dtypes("number").to_numpy().ravel():
            assert f"{value:.4f}" in report, (name, value)


def test_every_table_i_model_has_a_validation_row(results):
    folder, _ = results
    df = pd.read_csv(folder / "tables" / "table_i_validation.csv", index_col=0)
    assert {"DeepPCO", "Two-stream", "ResNet18", "DeepVO", "PointNet", "PointGrid",
            "Mean motion (training mean)"} <= set(df.index)
    # the column the choices are judged by, from the table's own t_rel: negative below the floor
    floor = df.loc["Mean motion (training mean)", "val: t_rel (m)"]
    np.testing.assert_allclose(df["t_rel vs mean motion (%)"],
                               100 * (df["val: t_rel (m)"] / floor - 1), atol=1e-9)
