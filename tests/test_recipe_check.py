"""The recipe check: the paper's TrainConfig at a small profile's sizes, its verdicts, its files."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import yaml

from pco.config.profile import load_config
from pco.studies import recipe_check as rc


def _truth(n=120, seed=0):
    rng = np.random.default_rng(seed)
    y = np.zeros((n, 6))
    y[:, 0] = 0.8 + 0.3 * rng.standard_normal(n)
    y[:, 1] = 0.02 * rng.standard_normal(n)
    y[:, 5] = 0.01 * rng.standard_normal(n)
    return y


def test_a_constant_prediction_is_called_collapsed_and_a_moving_one_is_not():
    truth = _truth()
    mean = np.tile(truth.mean(axis=0), (len(truth), 1))
    row = rc.spread_row("m", truth, mean + 1e-4, mean)  # a constant, slightly off the mean
    assert row["verdict"].startswith("collapsed") and row["spread ratio"] < 1e-9
    assert rc.collapsed_models([row]) == ["m"]
    # 8 % of the true swing on top of the mean: still collapsed (under 10 %)
    swing = truth - truth.mean(axis=0)
    row = rc.spread_row("m", truth, mean + 0.08 * swing, mean)
    assert row["spread ratio"] == pytest.approx(0.08) and row["verdict"].startswith("collapsed")
    # 60 % of the swing: moves, and is closer to the truth than the mean: learns
    row = rc.spread_row("m", truth, mean + 0.6 * swing, mean)
    assert row["verdict"].startswith("learns") and row["t_rel vs mean motion (%)"] < 0
    assert row["std x: predicted / true (m)"] == (f"{0.6 * truth[:, 0].std():.4f} / "
                                                  f"{truth[:, 0].std():.4f}")
    # moving the wrong way: spread, but worse than the mean-motion predictor
    row = rc.spread_row("m", truth, mean - 0.6 * swing, mean)
    assert row["verdict"].startswith("moves") and row["t_rel vs mean motion (%)"] > 0
    assert rc.collapsed_models([row]) == []
    # as far from the truth as the mean is, frame by frame (0.5 m), though moving: not below it
    tie = _forward(0.5, 1.5, 0.5, 1.5)
    row = rc.spread_row("m", tie, _forward(0.0, 2.0, 0.0, 2.0), _forward(1.0, 1.0, 1.0, 1.0))
    assert row["t_rel (m)"] == row["mean motion t_rel (m)"]
    assert row["verdict"] == "moves, not yet below the mean-motion predictor"


def test_the_check_trains_the_paper_profiles_training_config_at_quick_sizes():
    cfg = rc.base_config()
    paper, quick = load_config("paper"), load_config("quick")
    assert {**cfg.train.__dict__, "num_workers": 0} == {**paper.train.__dict__, "num_workers": 0}
    assert (cfg.train.lr, cfg.train.batch_size, cfg.train.k) == (1e-4, 8, 100.0)
    assert not (cfg.train.standardize or cfg.train.reverse_aug or cfg.train.mirror_aug)
    assert cfg.train.dropout is None and cfg.train.val_fraction == 0 and cfg.recipes == {}
    assert (cfg.encoding, cfg.model) == (quick.encoding, quick.model)
    assert cfg.data.test == ["08", "09"] and not {"04", "10"} & set(cfg.data.sequences)
    assert "08" not in cfg.data.train and cfg.data_root == quick.data_root
    with pytest.raises(rc.RecipeCheckError, match="never a test drive"):
        rc.base_config(held_out=["04"])


def test_the_check_end_to_end_on_a_tiny_world(tmp_path, monkeypatch):
    monkeypatch.setenv("PCO_HOME", str(tmp_path))
    profile = yaml.safe_load(open(rc.__file__.replace("studies/recipe_check.py", "config/profiles/tiny.yaml")))
    profile.update(name="tiny-recipe")
    profile["data"].update(sequences=["00", "01", "04", "10"], train=["00", "01"], frames=24)
    path = tmp_path / "tiny-recipe.yaml"
    path.write_text(yaml.safe_dump(profile))
    cfg = rc.base_config(str(path), "paper", ["01"])
    rows, curves = rc.run_check(cfg, ["deeppco"], steps=4, chunks=2, verbose=False)
    assert len(curves["deeppco"]) == 2 and all(np.isfinite(curves["deeppco"]))
    row = rows[0]
    assert row["steps"] == 4 and row["batch"] == 8
    # the mean-motion predictor from drive 00's pairs, measured on all of drive 01
    from pco.evaluation.experiments import relative_targets
    from pco.evaluation.metrics import relative_rmse

    truth, train = relative_targets(cfg, "01"), relative_targets(cfg, "00")
    floor = relative_rmse(truth, np.tile(train.mean(axis=0), (len(truth), 1)))["t_rel_m"]
    assert row["mean motion t_rel (m)"] == pytest.approx(floor)
    md = rc.write_check(cfg, rows, curves, tmp_path / "report")
    back = pd.read_csv(tmp_path / "report" / "recipe-check.csv")
    assert back.loc[0, "model"] == "deeppco" and back.loc[0, "t_rel (m)"] == pytest.approx(
        row["t_rel (m)"])
    assert "Adam (0.9, 0.999) at 0.0001, batch 8, k = 100" in md.read_text()
    assert rc.read_collapsed(tmp_path / "report") == rc.collapsed_models(rows)
    with pytest.raises(rc.RecipeCheckError, match="multiple of chunks"):
        rc.check_model(cfg, "deeppco", 5, 2, tmp_path / "runs", verbose=False)


def test_only_a_run_with_every_setting_of_the_papers_recipe_trains_it():
    """trains_paper_recipe needs all of Section V-B's settings, not any one of them."""
    paper = load_config("paper")
    assert rc.trains_paper_recipe(paper)
    for field, value in (("lr", paper.train.lr * 2), ("batch_size", paper.train.batch_size + 1),
                         ("reverse_aug", not paper.train.reverse_aug)):
        one_off = load_config("paper", {f"train.{field}": value})  # the rest as the paper's
        assert not rc.trains_paper_recipe(one_off), field
    assert not rc.trains_paper_recipe(load_config("tiny"))


def _forward(*steps):
    """(N, 6) relative poses that move only along x, m per pair."""
    y = np.zeros((len(steps), 6))
    y[:, 0] = steps
    return y


def test_the_check_holds_out_whole_training_drives_only():
    cfg = rc.base_config(held_out=["09"])  # quick's own held-out drive 08 trains here
    quick = load_config("quick")
    assert cfg.data.train == [*quick.data.train, "08"] and cfg.data.test == ["09"]
    assert cfg.data.sequences == [*cfg.data.train, "09"]
    assert cfg.data.val == [] and cfg.data.held_out == [] and cfg.train.num_workers == 0
    assert cfg.data.synthetic_root == str(quick.data_root)
    for bad in (["04"], [], ["08", "10"]):
        with pytest.raises(rc.RecipeCheckError, match="never a test drive"):
            rc.base_config(held_out=bad)


def test_check_model_trains_the_steps_in_chunks_and_measures_the_held_out_drives(
        tmp_path, monkeypatch, capsys):
    """check_model with the training and the data stubbed: the epochs and steps it asks of
    fit, and its row from hand-made targets (held-out drives at 1 then 3 m a pair, training
    drives at 1 m, a model that predicts half-way between the truth and 1 m)."""
    import json
    from types import SimpleNamespace

    cfg = rc.base_config()
    epochs, asked = cfg.train.epochs, {}
    truth = {"08": _forward(1.0, 3.0), "09": _forward(1.0, 3.0)}

    def fit(mcfg, model_name, run_dir, max_steps, **kwargs):
        asked.update(model=model_name, epochs=mcfg.train.epochs, max_steps=max_steps,
                     run_dir=run_dir, **kwargs)
        run_dir.mkdir(parents=True)
        (run_dir / "run.json").write_text(json.dumps({"amp": "bf16"} if model_name == "deeppco"
                                                     else {}))
        return SimpleNamespace(model="weights", dir=run_dir, history=[
            {"train_loss": 0.5}, {"train_loss": 0.375}, {"train_loss": np.float32(0.25)}])

    def relative_targets(c, s):
        assert c.train.epochs == 3  # the check's copy, its epochs the chunks
        return truth.get(s, _forward(1.0, 1.0))

    def predict_sequence(model, c, name, s):
        assert (model, c.train.epochs, name) == ("weights", 3, "deeppco")
        return (truth[s] + _forward(1.0, 1.0)) / 2

    clock = iter([100.0, 102.345])
    monkeypatch.setattr(rc, "time", SimpleNamespace(perf_counter=lambda: next(clock)))
    monkeypatch.setattr("pco.training.train.fit", fit)
    monkeypatch.setattr("pco.evaluation.experiments.relative_targets", relative_targets)
    monkeypatch.setattr("pco.evaluation.experiments.predict_sequence", predict_sequence)
    row, curve = rc.check_model(cfg, "deeppco", 6, 3, tmp_path / "runs")
    assert asked == {"model": "deeppco", "epochs": 3, "max_steps": 2,
                     "run_dir": tmp_path / "runs" / "deeppco", "checkpoints": False,
                     "progress": False, "verbose": False}
    assert type(asked["max_steps"]) is int  # steps per chunk, whole
    assert cfg.train.epochs == epochs  # the check's config is left as it was
    assert curve == [0.5, 0.375, 0.25] and all(type(x) is float for x in curve)
    assert list(row)[:6] == ["model", "steps", "batch", "seconds", "loss: first / last chunk",
                             "precision"]
    assert (row["model"], row["steps"], row["batch"], row["precision"]) == ("deeppco", 6, 8, "bf16")
    assert row["loss: first / last chunk"] == "0.5 / 0.25" and row["seconds"] == 2.3
    # errors 0 and 1 m against the mean motion's 0 and 2 m: sqrt(1 / 6) against sqrt(2 / 3)
    assert row["t_rel (m)"] == pytest.approx(6 ** -0.5)
    assert row["mean motion t_rel (m)"] == pytest.approx((2 / 3) ** 0.5)
    assert row["t_rel vs mean motion (%)"] == pytest.approx(-50.0)
    assert row["spread ratio"] == pytest.approx(0.5) and row["verdict"].startswith("learns")
    assert row["r_rel (deg)"] == 0.0 and row["mean motion r_rel (deg)"] == 0.0
    assert capsys.readouterr().out == (
        "deeppco: 6 steps in 2 s, loss 0.5 -> 0.25, t_rel 0.4082 m vs mean motion 0.8165 m, "
        "spread ratio 0.500: learns (below the mean-motion predictor)\n")
    monkeypatch.setattr(rc, "time", SimpleNamespace(perf_counter=lambda: 0.0))
    monkeypatch.setattr("pco.evaluation.experiments.predict_sequence",
                        lambda model, c, name, s: (truth[s] + _forward(1.0, 1.0)) / 2)
    # as many steps as chunks: one step each; no mixed precision in run.json
    assert rc.check_model(cfg, "two_stream", 3, 3, tmp_path / "runs", verbose=False)[0][
        "precision"] == "float32"
    for steps, chunks in ((2, 3), (5, 3)):
        with pytest.raises(rc.RecipeCheckError, match=f"steps {steps}: must be a multiple"):
            rc.check_model(cfg, "deeppco", steps, chunks, tmp_path / "runs", verbose=False)


def test_run_check_checks_every_model_into_one_folder(monkeypatch):
    cfg = rc.base_config()
    calls = []

    def check_model(c, name, steps, chunks, runs_dir, verbose):
        assert c is cfg
        calls.append((name, steps, chunks, runs_dir, verbose))
        return {"model": name}, [float(len(calls))]

    monkeypatch.setattr(rc, "check_model", check_model)
    rows, curves = rc.run_check(cfg, ["deeppco", "pointnet"], steps=20, chunks=5, verbose=False)
    assert rows == [{"model": "deeppco"}, {"model": "pointnet"}]
    assert curves == {"deeppco": [1.0], "pointnet": [2.0]}
    assert calls == [(m, 20, 5, cfg.runs_dir / "recipe-check", False)
                     for m in ("deeppco", "pointnet")]
    calls.clear()
    rc.run_check(cfg)
    assert [c[0] for c in calls] == list(rc.MODELS) and calls[0][1:3] == (200, 10)
    assert calls[0][4] is True


def test_the_written_check_states_its_recipe_and_reads_back_what_collapsed(tmp_path,
                                                                          monkeypatch):
    cfg = rc.base_config()
    rows = [{"model": "deeppco", "steps": 200, "t_rel (m)": 0.12345,
             "verdict": "learns (below the mean-motion predictor)"},
            {"model": "pointnet", "steps": 400, "t_rel (m)": 0.5,
             "verdict": "collapsed (spread under 10% of the targets')"},
            {"model": "deepvo", "steps": 200, "t_rel (m)": 0.5,
             "verdict": "collapsed (spread under 10% of the targets')"}]
    curves = {"deeppco": [2.0, 1.0, 0.5], "pointnet": [3.0, 2.5], "deepvo": [1.0, 1.0, 1.0]}
    md = rc.write_check(cfg, rows, curves, tmp_path, "python -m pco recipe-check --steps 200")
    assert md == tmp_path / "recipe-check.md"
    text = md.read_text()
    t = cfg.train
    paragraphs = text.split("\n\n")
    assert paragraphs[0] == "# The paper's training recipe at small size"
    assert paragraphs[2] == (
        "Spread: the standard deviation over the frames of the predicted translation against the "
        "true one, per axis; the spread ratio is the ratio of their norms (a model that predicts "
        "a constant has 0, and under 0.1 it is called collapsed). The mean-motion predictor "
        "outputs the mean relative pose of the training drives.")
    assert paragraphs[3] == pd.DataFrame(rows).set_index("model").to_markdown(floatfmt=".4f")
    assert paragraphs[4] == "Loss (Eq. 6, summed over the supervised sub-networks) per chunk:"
    assert paragraphs[1] == (
        "Written by `python -m pco recipe-check --steps 200`. Section V-B's settings, the "
        f"`paper` profile's training config unchanged: Adam (0.9, 0.999) at {t.lr:g}, batch 8, "
        "k = 100 in Eq. (6), no input standardisation, each model's own dropout, no "
        "augmentation, no validation tail, mixed precision where "
        "`pco.training.train.mixed_precision` uses it (see the precision column). At quick's "
        f"data and sizes: {cfg.encoding.height}x{cfg.encoding.width} panoramic images, networks "
        f"at width {cfg.model.width:g}, trained on drives {', '.join(cfg.data.train)} for 200, "
        "400 steps (cut into 3 chunks: the loss curve below), on the CPU. Measured on the whole "
        "drives 08, 09, held out from this training (the test drives 04 and 10 are not used).")
    assert "| deeppco  |     200 |      0.1235 |" in text
    assert "|       3 |       0.5 |      nan   |" in paragraphs[5]  # the loss table, chunks from 1
    assert paragraphs[6:] == ["Collapsed under the paper's recipe: pointnet, deepvo.\n"]
    loss = pd.read_csv(tmp_path / "loss-curves.csv")
    assert list(loss["chunk"]) == [1, 2, 3] and np.isnan(loss["pointnet"][2])
    assert rc.read_collapsed(tmp_path) == ["pointnet", "deepvo"]
    assert rc.read_collapsed(tmp_path / "nothing here") is None
    rc.write_check(cfg, rows[:1], {"deeppco": [1.0]}, tmp_path / "fine")
    text = (tmp_path / "fine" / "recipe-check.md").read_text()
    assert "Written by `python -m pco recipe-check`." in text
    assert text.endswith("\nNo model collapsed under the paper's recipe at this size.\n")
    # a relative folder is the project's, wherever the command runs
    monkeypatch.chdir(tmp_path)
    assert rc.read_collapsed(rc.REPORT_DIR) is not None
    assert rc.collapsed_models([{"model": "a"}, {"model": "b", "verdict": float("nan")}]) == []
