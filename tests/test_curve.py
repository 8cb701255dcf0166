"""The learning curve (pco.studies.curve): its pairs, schedule, statistics, fit and verdict on
hand-made numbers, and one tiny curve end to end."""

import json

import numpy as np
import pandas as pd
import pytest
import torch

from pco.cli import main as cli
from pco.config.profile import ConfigError, for_model, load_config
from pco.studies import curve, held_out


def test_pairs_are_shared_over_the_drives_and_the_tail_follows_them():
    assert curve.per_drive(10, 3) == [4, 3, 3]
    assert curve.per_drive(3200, 7) == [458] + [457] * 6
    assert curve.tail_of(179, 0.1) == 20  # what tail_split takes from a 199-pair drive
    assert curve.tail_of(5, 0.1) == 1  # at least one when a tail is asked
    assert curve.tail_of(100, 0.0) == 0
    cfg = load_config("tiny", {"train.val_fraction": 0.2})
    split = curve.split_for(cfg, 10, {"00": 20, "05": 20})
    assert split.train == [("00", 0, 5), ("05", 0, 5)]
    assert split.val == [("00", 5, 6), ("05", 5, 6)]  # 5 * 0.2 / 0.8 = 1.25 -> 1


def test_a_point_larger_than_its_drives_is_refused_by_name():
    cfg = load_config("tiny")
    with pytest.raises(curve.CurveError, match="drive 00 has 12 pairs.*12 \\+ 1"):
        curve.split_for(cfg, 12, {"00": 12})
    with pytest.raises(curve.CurveError, match="drive 00 has 12 pairs, the point needs 13;"):
        curve.split_for(cfg, 13, {"00": 12}, {"08": 50})


def test_with_validation_drives_a_point_picks_its_epoch_on_them_and_scores_the_stretch_after():
    cfg = load_config("quick")
    lengths = {"00": 199, "01": 199}
    split = curve.split_for(cfg, 200, lengths, {"08": 150, "09": 120})
    assert split.train == [("00", 0, 100), ("01", 0, 100)]
    assert split.val == [("08", 0, 150), ("09", 0, 120)]  # whole, as quick's own runs
    assert curve.tails(cfg, split, lengths) == [("00", 100, 111), ("01", 100, 111)]
    every = curve.split_for(cfg, 398, lengths, {"08": 150})
    assert every.train == [("00", 0, 199), ("01", 0, 199)]
    assert curve.tails(cfg, every, lengths) == []  # every pair trained on: no stretch after
    tiny = load_config("tiny")  # no data.val: the tails pick the epoch, and are the stretch
    split = curve.split_for(tiny, 10, {"00": 29})
    assert curve.tails(tiny, split, {"00": 29}) == split.val == [("00", 10, 11)]


def test_every_point_takes_the_same_steps_and_halves_at_the_same_fraction():
    cfg = load_config("quick")  # DeepPCO at batch 16, 3 epochs halved after 2: 4 copies a pair
    recipe = cfg.recipes["deeppco"]
    assert curve.schedule(cfg, 2786) == (recipe["epochs"], 697, recipe["lr_step"])  # quick's own
    assert curve.schedule(cfg, 1393) == (6, 349, 4)  # 7 drives' worth: 6 epochs halved after 4
    assert curve.schedule(cfg, 200) == (42, 50, 28)
    assert curve.schedule(cfg, 3200) == (3, 697, 2)  # 2.6 epochs' steps over 3
    for n in (100, 333, 1000, 5000):
        epochs, steps, lr_step = curve.schedule(cfg, n)
        assert abs(epochs * steps - cfg.curve.steps) < epochs  # equal compute, to an epoch
        assert steps <= -(-4 * n // 16)  # never more steps than an epoch has batches
        assert lr_step == max(1, int(epochs * 2 / 3 + 0.5))


def test_the_curves_largest_point_is_quicks_own_training_on_its_own_data():
    cfg = load_config("quick")
    assert curve.curve_drives(cfg) == cfg.data.train  # the fourteen drives
    assert max(cfg.curve.pairs) == 14 * (cfg.data.frames - 1)  # every pair of them
    ccfg, own = curve.curve_config(cfg), for_model(cfg, "deeppco")
    assert ccfg.data_root == own.data_root and ccfg.data.frames == own.data.frames
    assert ccfg.data.val == own.data.val == ["08", "09"]  # the epoch picked as quick picks it
    for key in ("batch_size", "lr", "epochs", "lr_step", "dropout", "mirror_aug", "reverse_aug"):
        assert getattr(ccfg.train, key) == getattr(own.train, key), key
    # the same steps: 3 epochs of every augmented pair at batch 16
    assert cfg.curve.steps == own.train.epochs * -(-4 * max(cfg.curve.pairs) // 16)
    assert curve.scored_drives(cfg) == ["08", "09", "11", "12", "13", "14", "16", "17", "18"]
    scfg = curve.scoring_config(cfg)
    assert scfg.data.test == [*curve.scored_drives(cfg), *cfg.unseen]
    assert held_out.drives(scfg) == curve.scored_drives(cfg)  # scored as the report scores
    tiny = load_config("tiny")
    assert curve.scored_drives(tiny) == ["01"] and curve.curve_drives(tiny) == ["00"]


def test_the_curve_drives_leave_out_the_held_out_and_test_drives():
    paper = load_config("paper")  # its own training drives less the two it is scored on
    assert curve.curve_drives(paper) == ["00", "01", "02", "03", "05", "06", "07"]
    with pytest.raises(ConfigError, match="curve.held_out"):
        load_config("quick", {"curve.held_out": ["04"]})
    with pytest.raises(curve.CurveError, match="no drive to be scored on: name curve.held_out"):
        curve.curve_drives(load_config("tiny", {"curve.held_out": []}))
    with pytest.raises(curve.CurveError, match="none scored"):
        curve.curve_drives(load_config("quick", {"curve.train": ["00", "08"]}))
    with pytest.raises(curve.CurveError, match="bad: 30"):
        curve.curve_drives(load_config("quick", {"curve.train": ["00", "30"]}))


def rows(values: dict) -> list[dict]:
    """Runs of invented scores: pairs -> list over seeds of (deeppco, mean motion)."""
    out = []
    for n, per_seed in values.items():
        for seed, (ours, floor) in enumerate(per_seed):
            out.append({"pairs": n, "seed": seed, "deeppco": ours, "translation_subnet": ours,
                        "flownet_subnet": ours * 0.8, "mean_motion": floor,
                        "tail_deeppco": ours / 3, "tail_mean_motion": floor})
    return out


def test_summary_means_spreads_and_change_against_the_constant_guess():
    s = curve.summarise(rows({100: [(0.3, 0.2), (0.5, 0.2)], 400: [(0.1, 0.2), (0.2, 0.2)]}))
    assert s.loc[100, "deeppco mean"] == pytest.approx(0.4)
    assert s.loc[100, "deeppco std"] == pytest.approx(np.std([0.3, 0.5], ddof=1))
    assert s.loc[400, "vs mean motion (%)"] == pytest.approx(-25.0)
    assert list(s["seeds"]) == [2, 2]


def test_power_law_recovers_a_known_law_and_solves_for_the_goal():
    a, b = 4.0, 0.5
    s = curve.summarise(rows({n: [(a * n ** -b, 0.5)] for n in (100, 400, 1600)}))
    fit = curve.power_law(s)
    assert fit["a"] == pytest.approx(a) and fit["b"] == pytest.approx(b)
    # 0.7 * 0.5 = 4 n^-0.5  ->  n = (4 / 0.35)^2
    assert fit["pairs_for_goal"] == pytest.approx((4 / 0.35) ** 2)
    assert fit["at_paper_m"] == pytest.approx(4 * 21_700 ** -0.5)
    assert fit["range"] == (100, 1600)
    flat = curve.summarise(rows({100: [(0.3, 0.5)], 400: [(0.2, 0.5)], 1600: [(0.25, 0.5)]}))
    assert curve.power_law(flat) is None  # rising at the largest size: nothing to extrapolate


def test_the_goal_is_below_the_largest_points_constant_guess_not_the_first():
    """power_law's goal: TARGET_GAIN below the mean motion of the largest point."""
    s = curve.summarise(rows({100: [(0.4, 0.9)], 400: [(0.2, 0.6)], 1600: [(0.1, 0.5)]}))
    fit = curve.power_law(s)
    assert fit["goal_m"] == pytest.approx((1 - curve.TARGET_GAIN) * 0.5)  # 0.35, not 0.63
    assert fit["pairs_for_goal"] == pytest.approx((fit["a"] / fit["goal_m"]) ** (1 / fit["b"]))


def test_verdict_sentences_carry_the_numbers():
    s = curve.summarise(rows({200: [(0.30, 0.20)], 800: [(0.16, 0.20)], 3200: [(0.12, 0.20)]}))
    lines = curve.verdict(s, curve.power_law(s))
    assert "from 0.300 to 0.120 m" in lines[0] and "40 % below" in lines[0]
    assert "30% below the constant guess from 3,200 pairs on" in lines[1]
    assert "FlowNet sub-network's own translation is the better one (0.096 m" in lines[2]
    assert ("on the stretch after their pairs the runs are 80 % below" in lines[3]
            and "held-out drives 40 % below" in lines[3])
    assert "pairs^-0." in lines[4]
    assert lines[0].endswith("(± 0.000 over 1 seed at the largest), 40 % below the mean-motion "
                             "predictor (0.200 m).")
    assert lines[3].endswith("held-out drives 40 % below it: the tails, on the streets and at "
                             "the speeds of the training pairs, flatter them.")
    assert lines[4].startswith("A power law fitted to the means (200-3,200 pairs: t_rel ~ pairs^-")
    none = curve.summarise(rows({200: [(0.30, 0.20)], 800: [(0.25, 0.20)]}))
    assert curve.verdict(none, None)[1] == "At no size is it 30% below the constant guess."
    assert curve.verdict(none, None)[-1] == (
        "The curve is not still falling at its largest size: no power law fitted.")


def test_the_verdict_at_its_edges():
    # exactly 30 % below counts; the Translation Sub-Network the better head; tails no kinder
    # than the held-out drives (0.7 of the constant guess on both)
    made = rows({200: [(0.5, 0.5)], 800: [(0.35, 0.5)]})
    for r in made:
        r["flownet_subnet"], r["tail_deeppco"], r["tail_mean_motion"] = 0.9, 0.7, 1.0
    s = curve.summarise(made)
    lines = curve.verdict(s, None)
    assert "(± 0.000 over 1 seed at the largest)" in lines[0]
    assert lines[1] == "It is 30% below the constant guess from 800 pairs on."
    assert lines[2] == ("At 800 pairs the Translation Sub-Network's own translation is the better "
                        "one (0.350 m against 0.900 m).")
    assert lines[3].endswith("here the tails are no kinder than the held-out drives.")
    s2 = curve.summarise(rows({200: [(0.35, 0.5), (0.33, 0.5)], 800: [(0.3, 0.5), (0.32, 0.5)]}))
    assert "over 2 seeds at the largest" in curve.verdict(s2, None)[0]
    # tails at 0.3 / 0.5 kinder than held out at 0.3 / 0.2, though 0.3 x 0.5 > 0.3 x 0.2
    made = rows({200: [(0.3, 0.2)]})
    made[0]["tail_deeppco"], made[0]["tail_mean_motion"] = 0.3, 0.5
    assert curve.verdict(curve.summarise(made), None)[3].endswith("flatter them.")
    # a point of one seed has no spread (0, not NaN); the seeds come first
    one = curve.summarise(rows({200: [(0.3, 0.2)], 800: [(0.2, 0.2), (0.4, 0.2)]}))
    assert one.loc[200, "deeppco std"] == 0.0 and list(one.columns)[0] == "seeds"
    # no law for a curve flat at its end, nor for one rising overall though falling at its end
    flat_end = curve.summarise(rows({100: [(0.5, 0.5)], 400: [(0.3, 0.5)], 1600: [(0.3, 0.5)]}))
    assert curve.power_law(flat_end) is None
    rising = curve.summarise(rows({100: [(0.1, 0.5)], 400: [(0.5, 0.5)], 1600: [(0.4, 0.5)]}))
    assert curve.power_law(rising) is None


def test_tiny_curve_end_to_end_reuses_its_runs_and_knows_when_it_is_stale(tmp_path, monkeypatch):
    monkeypatch.setenv("PCO_HOME", str(tmp_path))
    out = tmp_path / "report"
    argv = ["curve", "--profile", "tiny", "--out", str(out)]
    assert cli(argv) == 0
    table = pd.read_csv(out / "runs.csv")
    cfg = load_config("tiny")
    assert sorted(table["pairs"]) == sorted(cfg.curve.pairs)
    assert (table["steps"] == 6).all()  # the same steps at every size
    assert np.isfinite(table[["deeppco", "mean_motion", "tail_deeppco"]].to_numpy()).all()
    # Eq. 5 takes the translation from the Translation Sub-Network: the same t_rel
    assert np.allclose(table["deeppco"], table["translation_subnet"])
    saved = json.loads((tmp_path / "runs" / "curve-tiny" / "pairs8-seed0" / "curve.json")
                       .read_text())
    assert saved["row"]["pairs"] == 8
    plan = curve.plan_curve(cfg, torch.device("cpu"))
    assert {r["status"] for r in plan.runs} == {"reuse"} and plan.seconds == 0
    monkeypatch.setattr(cfg.curve, "report", str(out))
    assert curve.read_curve(cfg)[1] == []
    changed = load_config("tiny", {"train.lr": 0.01, "curve.report": str(out)})
    assert curve.read_curve(changed)[1] == ["training changed since it was made"]
    assert curve.plan_curve(changed, torch.device("cpu")).runs[0]["status"] == "train"


def test_the_command_names_what_is_wrong(capsys):
    assert cli(["curve", "--profile", "tiny", "--dry-run"]) == 0
    assert "pco curve: profile 'tiny'" in capsys.readouterr().out
    assert cli(["curve", "--profile", "nope"]) == 2
    assert "profile 'nope'" in capsys.readouterr().err


def test_the_curve_configs_leave_the_profile_as_it_was_and_its_identity_drops_paths_and_seeds(
        tmp_path, monkeypatch):
    from pco.data.synthetic import VERSION

    monkeypatch.setenv("PCO_HOME", str(tmp_path))
    cfg = load_config("tiny")
    before = cfg.to_dict()
    ccfg, scfg = curve.curve_config(cfg), curve.scoring_config(cfg)
    assert cfg.to_dict() == before  # both are copies
    assert (ccfg.data.val, ccfg.data.held_out, ccfg.data.unseen) == ([], [], [])
    assert ccfg.data.synthetic_root == cfg.data.synthetic_root  # the profile's own scans
    assert (scfg.data.train, scfg.data.val, scfg.data.held_out) == ([], ["01"], [])
    assert scfg.data.sequences == scfg.data.test == ["01"]
    ident = curve.identity(cfg)
    assert set(ident) == {"training", "world", "held_out", "unseen", "frames", "drives", "val",
                          "steps"}
    assert (ident["world"], ident["held_out"], ident["frames"], ident["drives"], ident["val"],
            ident["steps"]) == (VERSION, ["01"], cfg.data.frames, ["00"], [], 6)
    assert curve.identity(load_config("quick"))["unseen"] == ["30", "31", "32", "33", "34", "35"]
    assert not {"synthetic_root", "kitti_root", "sequences", "train", "test", "val"} & set(
        ident["training"]["data"])
    assert not {"seed", "seeds", "num_workers"} & set(ident["training"]["train"])
    assert not {"recipes", "name"} & set(ident["training"])
    # so a curve is the same whatever its seeds, workers or the folder its data are in
    other = load_config("tiny", {"train.seed": 7, "train.seeds": [5], "train.num_workers": 3,
                                 "data.synthetic_root": str(tmp_path / "elsewhere")})
    assert curve.identity(other) == ident
    assert curve.identity(load_config("tiny", {"data.kitti_root": str(tmp_path)}))["world"] is None


def test_the_schedule_counts_each_augmented_copy_and_a_split_may_fill_its_drive():
    cfg = load_config("quick")  # reverse and mirror: 4 samples a pair; batch 16
    assert curve.schedule(load_config("quick", {"train.reverse_aug": False}), 200) == (84, 25, 56)
    assert curve.schedule(load_config("quick", {"train.mirror_aug": False}), 200) == (84, 25, 56)
    assert curve.schedule(load_config("quick", {"train.reverse_aug": False,
                                                "train.mirror_aug": False}), 200) == (161, 13, 107)
    assert curve.schedule(cfg, 100_000) == (1, 2091, 1)  # more batches than steps: one epoch
    tails = load_config("tiny", {"train.val_fraction": 0.2})
    full = curve.split_for(tails, 8, {"00": 10})  # 8 pairs and a tail of 2: all of a 10-pair drive
    assert full.train == [("00", 0, 8)] and full.val == [("00", 8, 10)]
    one = curve.split_for(load_config("tiny", {"train.val_fraction": 0.0}), 1, {"00": 5})
    assert one.train == [("00", 0, 1)] and one.val == []


def test_a_curve_made_before_a_new_setting_is_not_stale_until_that_setting_changes():
    import json

    from pco.config.profile import load_config
    from pco.studies.crossval import with_overrides

    cfg = load_config("tiny")
    saved = json.loads(json.dumps(curve.identity(cfg)))
    del saved["training"]["train"]["yaw_aug"]  # as written by a pco without that setting
    del saved["training"]["train"]["skips"]
    del saved["training"]["train"]["scale_aug"]
    del saved["training"]["encoding"]["depth_dtype"]
    assert all(curve.same_identity(saved, curve.identity(cfg)).values())
    changed = with_overrides(cfg, {"train.yaw_aug": 90.0})
    same = curve.same_identity(saved, curve.identity(changed))
    assert same == {**{k: True for k in same}, "training": False}


def test_the_curve_depends_on_the_recipes_halving_share_not_on_its_epochs():
    from pco.config.profile import load_config
    from pco.studies.crossval import with_overrides

    cfg = load_config("tiny")
    at = lambda epochs, step: curve.identity(  # noqa: E731
        with_overrides(cfg, {"train.epochs": epochs, "train.lr_step": step}))
    assert all(curve.same_identity(at(6, 4), at(3, 2)).values()), "the same schedule"
    assert curve.schedule(with_overrides(cfg, {"train.epochs": 6, "train.lr_step": 4}), 200) \
        == curve.schedule(with_overrides(cfg, {"train.epochs": 3, "train.lr_step": 2}), 200)
    assert not curve.same_identity(at(6, 4), at(6, 5))["training"], "halved later: another curve"


def test_the_curves_schedule_is_what_fit_trains_though_quicks_recipe_sets_epochs():
    from pco.config.profile import for_model

    ccfg = curve.curve_config(load_config("quick"))
    ccfg.train.epochs, ccfg.train.lr_step = curve.schedule(load_config("quick"), 200)[::2]
    trained = for_model(ccfg, "deeppco").train  # what fit applies before it trains
    assert (trained.epochs, trained.lr_step) == (42, 28)
    assert (trained.batch_size, trained.lr) == (16, 0.0006)  # the recipe, merged already


def test_a_points_mean_motion_is_the_mean_of_its_training_pairs_not_its_tail(tmp_path,
                                                                            monkeypatch):
    """run_point's floor: the mean-motion predictor of the run's training pairs, scored on the
    held-out drives and on the tail (everything but the arithmetic stubbed: no data, no run)."""
    import importlib
    from types import SimpleNamespace

    from pco.training.splits import Split

    runs = importlib.import_module("pco.studies.curve.runs")

    def forward(*steps):  # (N, 6) relative poses that move only along x, m per pair
        y = np.zeros((len(steps), 6))
        y[:, 0] = steps
        return y

    # drive 00: 4 training pairs at 1 m, then a 2-pair tail at 2 m; held-out drive 20 at 1 m
    targets = {"00": forward(1, 1, 1, 1, 2, 2), "20": forward(1, 1, 1, 1, 1)}
    ccfg = SimpleNamespace(train=SimpleNamespace(), data=SimpleNamespace(train=["00"], val=[]))
    scfg = SimpleNamespace(data=SimpleNamespace(test=["20"]))
    model = SimpleNamespace(combine=lambda h: torch.cat([h[0, :, :3], h[1, :, 3:]], dim=1))

    def fit(cfg, model_name, run_dir, **kwargs):
        run_dir.mkdir(parents=True)
        (run_dir / "run.json").write_text("{}")
        return SimpleNamespace(best_epoch=1, model=model)

    def predict(model, c, name, s, head=None, heads=False):  # no motion, from every head
        return np.zeros((2, *targets[s].shape)) if heads else np.zeros_like(targets[s])

    split = Split(train=[("00", 0, 4)], val=[("00", 4, 6)])
    for name, value in {"finished": lambda *a: None, "curve_config": lambda c: ccfg,
                        "scoring_config": lambda c: scfg, "schedule": lambda c, n: (1, 2, 1),
                        "split_for": lambda c, n, lengths, val: split,
                        "scored_drives": lambda c: ["20"],
                        "run_folder": lambda c, n, seed: tmp_path / "point",
                        "identity": lambda c: {}}.items():
        monkeypatch.setattr(runs, name, value)
    monkeypatch.setattr("pco.training.train.fit", fit)
    monkeypatch.setattr("pco.training.training_data.prepare_data", lambda *a, **k: None)
    monkeypatch.setattr("pco.data.ensure_dataset", lambda *a, **k: None)
    monkeypatch.setattr("pco.evaluation.experiments.relative_targets", lambda c, s: targets[s])
    monkeypatch.setattr("pco.evaluation.predictions.predict_sequence", predict)
    row = runs.run_point(load_config("tiny"), 4, 0, verbose=False)
    # the training pairs' mean is 1 m: exact on the held-out drive, 1 m short on the tail
    # (t_rel pools the three axes: an error of 1 m along x alone is 1 / sqrt(3))
    assert row["mean_motion"] == pytest.approx(0.0, abs=1e-6)
    assert row["tail_mean_motion"] == pytest.approx(1 / 3 ** 0.5)
    assert row["deeppco"] == pytest.approx(1 / 3 ** 0.5)  # predicting no motion at 1 m a pair
    assert row["translation_subnet"] == row["flownet_subnet"] == row["deeppco"]
    assert row["deeppco_bias"] == pytest.approx(100.0)  # no motion: 100 % short on each half
    assert "unseen_deeppco" not in row  # tiny has no drives of unseen styles


def test_the_mean_abs_bias_averages_both_halves_of_every_drive():
    scores = {"bias": {"30": {"first_pct": -10.0, "second_pct": 4.0, "first_m": 0, "second_m": 0},
                       "31": {"first_pct": 2.0, "second_pct": -8.0, "first_m": 0, "second_m": 0}}}
    assert curve.mean_abs_bias(scores) == pytest.approx(6.0)


def test_a_runs_time_is_its_samples_over_the_timed_rate():
    """CurvePlan.run_seconds: epochs x steps x DeepPCO's batch over samples/s; reused: none."""
    from pco.config import for_model

    cfg = load_config("quick")
    assert for_model(cfg, curve.MODEL).train.batch_size == 16  # quick's DeepPCO recipe
    runs = [{"pairs": 200, "seed": 0, "epochs": 3, "steps": 10, "status": "train"},
            {"pairs": 200, "seed": 1, "epochs": 3, "steps": 10, "status": "reuse"}]
    plan = curve.CurvePlan(cfg, "CPU", runs, samples_per_s=8.0)
    assert plan.run_seconds(runs[0]) == pytest.approx(3 * 10 * 16 / 8.0)  # 60 s
    assert plan.seconds == pytest.approx(60.0)  # the reused run costs nothing


class _Figure:
    """Stands in for a matplotlib figure: records what it is saved as, writes an empty file."""

    def __init__(self, made_from, saved):
        self.made_from, self.saved = made_from, saved

    def savefig(self, path, **kwargs):
        self.saved.append((path.name, kwargs, self.made_from))
        path.write_bytes(b"")


def test_the_curve_report_is_written_from_its_rows_and_read_back(tmp_path, monkeypatch, capsys):
    """write_curve on hand-made rows (the plots stubbed): curve.md's run line, table and verdict,
    runs.csv read back by read_curve as the same rows, identity.json telling when it is stale."""
    import importlib

    from pco.config import for_model, relative_path

    findings = importlib.import_module("pco.studies.curve.findings")
    saved = []
    monkeypatch.setattr("pco.viz.curve.plot_curve",
                        lambda summary, fit: _Figure(("curve", list(summary.index), fit), saved))
    monkeypatch.setattr("pco.viz.curve.plot_tails", lambda rows: _Figure(("tails", len(rows)), saved))
    report = tmp_path / "report"
    cfg = load_config("quick", {"curve.report": str(report)})  # DeepPCO's recipe: batch 16
    made = rows({200: [(0.30, 0.20), (0.32, 0.20)], 800: [(0.16, 0.20)], 3200: [(0.12, 0.20)]})
    for i, r in enumerate(made):
        r["precision"] = "bf16" if i else "float32"
    md = curve.write_curve(cfg, made, report, "python -m pco curve", 3570.0, "a test machine")
    assert md == report / "curve.md"
    summary = curve.summarise(made)
    fit = curve.power_law(summary)
    tight = {"dpi": 110, "bbox_inches": "tight"}
    assert saved == [("curve.png", tight, ("curve", [200, 800, 3200], fit)),
                     ("tails.png", tight, ("tails", 4))]
    t = for_model(cfg, "deeppco").train
    assert (t.batch_size, t.lr) == (16, 0.0006)
    assert md.read_text().split("\n\n") == [
        "# How much data DeepPCO needs: the learning curve",
        "Written by `python -m pco curve` on a test machine, 60 min wall (bf16, float32 "
        f"training). Profile `quick`: DeepPCO at width {cfg.model.width:g}, "
        f"{cfg.encoding.height}x{cfg.encoding.width} images, the profile's recipe (batch 16, lr "
        f"0.0006), {cfg.curve.steps} optimizer steps per run at every size; the first pairs of "
        "each of drives 00, 01, 02, 03, 05, 06, 07, 22, 23, 24, 25, 27, 28, 29 "
        f"({relative_path(curve.curve_config(cfg).data_root)}, the profile's own: its largest "
        "point is the profile's training set), each run's epoch picked on the whole drives 08, "
        "09; scored on the whole drives 08, 09, 11, 12, 13, 14, 16, 17, 18 and on those of "
        "unseen styles 30, 31, 32, 33, 34, 35, never trained on (the test drives are not used).",
        "t_rel (m), the mean over the drives of each drive's own (Table I's RMSE), on the "
        "held-out drives of the training styles; unseen: on the drives of unseen styles; tail: on "
        "the stretch after each run's pairs, pooled (none at the largest point, which trains on "
        "every pair). Speed bias: the mean over the drives' halves of the absolute forward-speed "
        "bias. The mean over seeds, and DeepPCO's spread (std, ddof 1). SN: DeepPCO's "
        "sub-networks, each head's own translation.",
        findings._markdown(curve.display_table(summary)),
        "![curve](curve.png)", "![tails](tails.png)", "## What it shows",
        "\n".join(f"- {line}" for line in curve.verdict(summary, fit)) + "\n"]
    # 200 pairs: two seeds, the mean of 0.30 and 0.32 and their spread (std, ddof 1)
    assert "|     200 |       2 |        0.3100 |          0.0141 |" in md.read_text()
    for name in ("runs.csv", "curve.csv", "curve.png", "tails.png"):
        assert (report / name).is_file(), name
    assert (report / "identity.json").read_text() == json.dumps(curve.identity(cfg), indent=1)
    back, stale = curve.read_curve(cfg)
    assert stale == [] and back == made
    assert curve.curve_rows(cfg) == made and capsys.readouterr().out == ""
    changed = load_config("quick", {"curve.report": str(report), "curve.steps": 7,
                                    "curve.held_out": ["08"]})
    assert curve.read_curve(changed)[1] == ["held_out changed since it was made",
                                            "steps changed since it was made"]
    assert curve.curve_rows(changed) == made
    assert capsys.readouterr().out == (
        f"note: the curve in {relative_path(report)} is stale (held_out changed since it was "
        "made; steps changed since it was made); `make curve` remakes it\n")
    curve.curve_rows(changed, verbose=False)
    assert capsys.readouterr().out == ""
    monkeypatch.setattr(findings, "run_curve", lambda c, verbose: ["trained", c.name, verbose])
    assert curve.curve_rows(load_config("tiny"), verbose=False) == ["trained", "tiny", False]
    with pytest.raises(curve.CurveError, match="no learning curve at .*runs.csv.*make curve "
                                               "PROFILE=tiny"):
        curve.read_curve(load_config("tiny", {"curve.report": str(tmp_path / "none")}))
    # written again into the same folder, and into one whose parents do not exist yet; rows
    # without a precision were trained in float32
    for folder in (report, tmp_path / "a" / "b"):
        plain = [{k: v for k, v in r.items() if k != "precision"} for r in made]
        curve.write_curve(cfg, plain, folder, "make curve", 60.0, "m")
        assert "1 min wall (float32 training)" in (folder / "curve.md").read_text()


def test_the_unseen_styles_get_their_columns_and_a_sentence_and_a_point_without_tail_is_skipped():
    made = rows({200: [(0.30, 0.20)], 800: [(0.16, 0.20)]})
    for r, unseen in zip(made, (0.40, 0.18)):
        r.update(unseen_deeppco=unseen, unseen_mean_motion=0.25, unseen_bias=12.0,
                 deeppco_bias=6.0)
    made[-1]["tail_deeppco"] = made[-1]["tail_mean_motion"] = np.nan  # every pair: no tail
    s = curve.summarise(made)
    assert s.loc[800, "unseen vs mean motion (%)"] == pytest.approx(-28.0)
    table = curve.display_table(s)
    assert table.loc[800, "unseen: DeepPCO (m)"] == pytest.approx(0.18)
    assert table.loc[200, "unseen: DeepPCO vs mean motion (%)"] == pytest.approx(60.0)
    assert table.loc[800, "unseen: DeepPCO speed bias (%)"] == pytest.approx(12.0)
    lines = curve.verdict(s, None)
    assert lines[3] == ("On the drives of unseen styles it goes from 0.400 to 0.180 m (± 0.000), "
                        "28 % below their mean-motion predictor (0.250 m), its speed off by 12.0 % "
                        "on a half on average against 6.0 % on the held-out drives of the "
                        "training styles.")
    assert lines[4].startswith("At 200 pairs, on the stretch after their pairs")  # the largest
    # point with a tail


def test_the_report_table_names_every_score_and_a_count_reads_as_a_count():
    s = curve.summarise(rows({200: [(0.30, 0.20), (0.34, 0.20)], 800: [(0.16, 0.20)]}))
    table = curve.display_table(s)
    assert list(table.columns) == [
        "seeds", "DeepPCO (m)", "DeepPCO ± (m)", "Translation SN (m)", "FlowNet SN (m)",
        "mean motion (m)", "tail: DeepPCO (m)", "tail: mean motion (m)",
        "DeepPCO vs mean motion (%)"]
    assert list(table["seeds"]) == ["2", "1"]
    assert table.loc[200, "DeepPCO (m)"] == pytest.approx(0.32)
    assert table.loc[200, "DeepPCO ± (m)"] == pytest.approx(np.std([0.30, 0.34], ddof=1))
    assert table.loc[800, "FlowNet SN (m)"] == pytest.approx(0.128)
    assert table.loc[800, "DeepPCO vs mean motion (%)"] == pytest.approx(-20.0)
    from pco.studies.curve.findings import _count

    assert [_count(n) for n in (999.4, 12_345.6, 4.5e9, 1e9)] == [
        "999", "12,300", "4.5e+09", "1e+09"]


def test_run_curve_runs_every_point_and_seed_smallest_first(monkeypatch):
    import importlib

    runs = importlib.import_module("pco.studies.curve.runs")
    cfg = load_config("tiny", {"curve.pairs": [24, 8], "curve.seeds": [1, 0]})

    def run_point(c, n, seed, verbose):
        assert c is cfg
        return n, seed, verbose

    monkeypatch.setattr(runs, "run_point", run_point)
    assert curve.run_curve(cfg, verbose=False) == [(8, 1, False), (8, 0, False), (24, 1, False),
                                                   (24, 0, False)]
    assert curve.run_curve(cfg)[0] == (8, 1, True)


def test_a_finished_run_is_reused_only_under_the_same_identity(tmp_path, monkeypatch):
    monkeypatch.setenv("PCO_HOME", str(tmp_path))
    cfg = load_config("tiny")
    assert curve.finished(cfg, 8, 0) is None  # not run yet
    folder = curve.run_folder(cfg, 8, 0)
    assert folder == cfg.runs_dir / "curve-tiny" / "pairs8-seed0"
    folder.mkdir(parents=True)
    (folder / "curve.json").write_text(json.dumps({"identity": curve.identity(cfg),
                                                   "row": {"pairs": 8, "deeppco": 0.5}}))
    assert curve.finished(cfg, 8, 0) == {"pairs": 8, "deeppco": 0.5}
    assert curve.finished(load_config("tiny", {"train.lr": 0.01}), 8, 0) is None
    (folder / "curve.json").write_text(json.dumps({"row": {"pairs": 8}}))  # no identity saved
    assert curve.finished(cfg, 8, 0) is None
    assert curve.report_folder(cfg) == curve.design.PROJECT_ROOT / "results" / "curve-tiny"
    assert curve.report_folder(load_config("tiny", {"curve.report": str(tmp_path)})) == tmp_path


def test_the_curve_plan_counts_its_runs_scans_and_bytes_and_asks_when_large(tmp_path,
                                                                            monkeypatch):
    """plan_curve with the trainer's timing and the free space stubbed; its first screen,
    its questions and its disk check on the numbers it holds."""
    from pco.report.plan import ASK_BYTES, ASK_SECONDS, _encoded_bytes

    from pco.config import work_root

    monkeypatch.setenv("PCO_HOME", str(tmp_path))
    asked = []

    def time_model(c, model, device):
        asked.append((c.data.synthetic_root, model, device))
        return 80.0, 0, 0

    monkeypatch.setattr("pco.training.costs.time_model", time_model)
    monkeypatch.setattr("pco.report.plan.free_space", lambda where: (
        3 * 2**30 if where == work_root() else 0, 0))
    cfg = load_config("tiny", {"curve.pairs": [8, 16], "curve.seeds": [0, 1]})
    plan = curve.plan_curve(cfg, "cpu", "a CPU")
    assert plan.cfg is cfg
    assert [(r["pairs"], r["seed"], r["status"]) for r in plan.runs] == [
        (8, 0, "train"), (8, 1, "train"), (16, 0, "train"), (16, 1, "train")]
    assert asked == [(curve.curve_config(cfg).data.synthetic_root, "deeppco", "cpu")]
    assert [(r["epochs"], r["steps"]) for r in plan.runs] == [curve.schedule(cfg, n)[:2]
                                                               for n in (8, 8, 16, 16)]
    ccfg = curve.curve_config(cfg)
    assert plan.scans == ccfg.data.frames * 2  # nothing simulated yet: drives 00 and 01
    per_scan = cfg.sensor.beams * cfg.sensor.azimuth_steps * 0.92 * 16  # returns x 16 bytes
    assert plan.data_bytes == int(plan.scans * (per_scan + _encoded_bytes(cfg, "panoramic") + 128))
    assert (plan.samples_per_s, plan.free, plan.device) == (80.0, 3 * 2**30, "a CPU")
    assert str(curve.plan_curve(cfg, "cpu").device) == "cpu"
    # a run finished under the same identity is reused; a drive the simulator finished (its
    # manifest, written last) is not redone, one without it is
    from pco.data.synthetic import MANIFEST

    folder = curve.run_folder(cfg, 16, 1)
    folder.mkdir(parents=True)
    (folder / "curve.json").write_text(json.dumps({"identity": curve.identity(cfg),
                                                   "row": {"pairs": 16}}))
    for seq in ("00", "01"):
        (ccfg.data_root / "sequences" / seq).mkdir(parents=True)
        (ccfg.data_root / "sequences" / seq / MANIFEST).write_text("{}")
    assert curve.plan_curve(cfg, "cpu").scans == 0
    (ccfg.data_root / "sequences" / "01" / MANIFEST).unlink()
    plan = curve.plan_curve(cfg, "cpu")
    assert plan.scans == ccfg.data.frames
    assert [r["status"] for r in plan.runs] == ["train", "train", "train", "reuse"]
    # a hand-made plan: 3 x 10 steps of batch 8 at 80 samples/s, 3 s a run; one reused
    runs = [{"pairs": 8, "seed": 0, "epochs": 3, "steps": 10, "status": "train"},
            {"pairs": 8, "seed": 1, "epochs": 3, "steps": 10, "status": "train"},
            {"pairs": 16, "seed": 0, "epochs": 3, "steps": 10, "status": "reuse"}]
    plan = curve.CurvePlan(cfg, "a CPU", runs, 80.0, scans=56, data_bytes=ASK_BYTES, free=ASK_BYTES)
    assert plan.seconds == pytest.approx(6.0)
    assert plan.questions() == [] and not plan.needs_asking()
    plan.check_disk()  # exactly the free space: fits
    assert plan.first_screen().splitlines() == [
        "pco curve: profile 'tiny', DeepPCO on 8, 16 distinct pairs from drives 00, scored on "
        "01 (whole, held out from every run)",
        "device: a CPU: 80 samples/s",
        "data: 56 scans to simulate (5.0 GB with their encoded cache), 5.0 GB free",
        "", "  pairs seed epochs  steps   min  status",
        "      8    0      3     30   0.1  train",
        "      8    1      3     30   0.1  train",
        "     16    0      3     30   0.1  reuse",
        "", "time: about 0 min for the 2 of 3 runs not finished yet (timed here; data and "
        "scoring on top)"]
    plan.data_bytes = ASK_BYTES + 2**30
    assert plan.questions() == ["the curve takes about 0.0 h and writes 6.0 GB"]
    assert plan.needs_asking()
    with pytest.raises(curve.CurveError, match="writes about 6.0 GB, 5.0 GB is free"):
        plan.check_disk()
    plan.data_bytes, plan.samples_per_s = 0, 2 * 3 * 10 * 8 / 4860.1  # 1.35 h, 81.0 min
    assert plan.questions() == ["the curve takes about 1.4 h and writes 0.0 GB"]
    assert "time: about 81 min for the 2 of 3 runs" in plan.first_screen()
    plan.samples_per_s = 2 * 3 * 10 * 8 / ASK_SECONDS  # exactly the limit: not asked
    assert plan.questions() == []
    quick = curve.CurvePlan(load_config("quick"), "a CPU", runs, 80.0)
    assert quick.first_screen().splitlines()[0] == (
        "pco curve: profile 'quick', DeepPCO on 175, 350, 700, 1393, 2786 distinct pairs from "
        "drives 00, 01, 02, 03, 05, 06, 07, 22, 23, 24, 25, 27, 28, 29, scored on 08, 09, 11, 12, "
        "13, 14, 16, 17, 18, 30, 31, 32, 33, 34, 35 (whole, held out from every run)")


def test_run_point_trains_its_pieces_with_its_schedule_and_records_its_row(tmp_path, monkeypatch,
                                                                           capsys):
    """run_point with every step stubbed and each stub checking what it is given: the configs,
    the data it prepares, the schedule fit trains, each head scored on the held-out drives, the
    tail, the precision, the row written beside the run; a finished point is not trained."""
    import importlib
    from types import SimpleNamespace

    from pco.training.splits import Split

    runs = importlib.import_module("pco.studies.curve.runs")
    cfg = load_config("tiny")

    def forward(*steps):
        y = np.zeros((len(steps), 6))
        y[:, 0] = steps
        return y

    ccfg = SimpleNamespace(name="ccfg", train=SimpleNamespace(),
                           data=SimpleNamespace(train=["00"], val=[]))
    scfg = SimpleNamespace(name="scfg", data=SimpleNamespace(test=["20"]))
    targets = {("ccfg", "00"): forward(1, 1, 1, 1, 2, 2), ("scfg", "20"): forward(1, 1, 1, 1)}
    calls = []
    weights = SimpleNamespace(name="weights",
                              combine=lambda h: torch.cat([h[0, :, :3], h[1, :, 3:]], dim=1))

    def record(name, value=None):
        def stub(*args, **kwargs):
            calls.append((name, *[getattr(a, "name", a) for a in args],
                          *sorted((k, getattr(v, "name", v)) for k, v in kwargs.items())))
            return value
        return stub

    def fit(c, model, run_dir, split, max_steps, checkpoints, progress, verbose):
        calls.append(("fit", c.name, model, run_dir.name, max_steps, checkpoints, progress, verbose,
                      (c.train.epochs, c.train.lr_step, c.train.seed)))
        run_dir.mkdir(parents=True)
        (run_dir / "run.json").write_text(json.dumps({"amp": "bf16"}))
        return SimpleNamespace(best_epoch=2, model=weights)

    def predict_sequence(model, c, name, s, heads=False):
        assert (model, name) == (weights, "deeppco")
        truth = targets[c.name, s]  # the translation head half short, the FlowNet head all
        return np.stack([truth * 0.5, truth * 0.0]) if heads else truth * 0.5

    split = Split(train=[("00", 0, 4)], val=[("00", 4, 6)])
    for name, value in {"finished": record("finished"), "curve_config": record("curve", ccfg),
                        "scoring_config": record("scoring", scfg),
                        "schedule": record("schedule", (3, 2, 1)),
                        "split_for": record("split_for", split),
                        "scored_drives": lambda c: ["20"],
                        "identity": lambda c: {"of": c.name},
                        "run_folder": lambda c, n, seed: tmp_path / f"{c.name}-{n}-{seed}"}.items():
        monkeypatch.setattr(runs, name, value)
    monkeypatch.setattr("pco.training.train.fit", fit)
    monkeypatch.setattr("pco.training.training_data.prepare_data", record("prepare"))
    monkeypatch.setattr("pco.data.ensure_dataset", record("ensure"))
    monkeypatch.setattr("pco.evaluation.experiments.relative_targets",
                        lambda c, s: targets[c.name, s])
    monkeypatch.setattr("pco.evaluation.predictions.predict_sequence", predict_sequence)
    row = runs.run_point(cfg, 4, 1)
    assert calls == [("finished", "tiny", 4, 1), ("curve", "tiny"), ("scoring", "tiny"),
                     ("schedule", "tiny", 4), ("prepare", "ccfg", "deeppco", ["00"], ("progress", False),
                      ("validation", [])),
                     ("ensure", "scfg", ("progress", False)),
                     ("split_for", "tiny", 4, {"00": 6}, {}),
                     ("fit", "ccfg", "deeppco", "tiny-4-1", 2, False, False, False, (3, 1, 1))]
    saved = (tmp_path / "tiny-4-1" / "curve.json").read_text()
    assert saved == json.dumps({"identity": {"of": "tiny"}, "row": row}, indent=1)
    seconds = row.pop("seconds")
    assert seconds >= 0 and seconds == round(seconds, 1)
    # held out at 1 m a pair: DeepPCO and its translation head half short (-50 % on both
    # halves), the FlowNet head all; the training pairs' mean (1 m) exact there, 1 m short on
    # the 2 m tail
    assert row == {"pairs": 4, "seed": 1, "epochs": 3, "steps": 6, "best epoch": 2,
                   "deeppco": pytest.approx(0.5 / 3 ** 0.5),
                   "translation_subnet": pytest.approx(0.5 / 3 ** 0.5),
                   "flownet_subnet": pytest.approx(1 / 3 ** 0.5), "mean_motion": pytest.approx(0.0),
                   "deeppco_bias": pytest.approx(50.0),
                   "tail_deeppco": pytest.approx(1 / 3 ** 0.5),
                   "tail_mean_motion": pytest.approx(1 / 3 ** 0.5), "precision": "bf16"}
    assert capsys.readouterr().out == (f"pairs      4 seed 1: 3 epochs x 2 steps in {seconds:.0f} "
                                       "s, held-out t_rel 0.2887 m (mean motion 0.0000)\n")
    # no tail (every pair trained on, the epoch picked on whole drives), no mixed precision
    monkeypatch.setattr(runs, "split_for", record("split_for", Split(train=[("00", 0, 6)],
                                                                     val=[("20", 0, 4)])))
    monkeypatch.setattr(runs, "run_folder", lambda c, n, seed: tmp_path / "plain")

    def fit_plain(c, model, run_dir, **kwargs):
        run_dir.mkdir(parents=True)
        (run_dir / "run.json").write_text("{}")
        return SimpleNamespace(best_epoch=1, model=weights)

    monkeypatch.setattr("pco.training.train.fit", fit_plain)
    plain = runs.run_point(cfg, 4, 0, verbose=False)
    assert "tail_deeppco" not in plain and plain["precision"] == "float32"
    assert capsys.readouterr().out == ""
    calls.clear()  # a finished point: its row, nothing trained
    monkeypatch.setattr(runs, "finished", lambda c, n, seed: {"pairs": n, "seed": seed})
    assert runs.run_point(cfg, 8, 2) == {"pairs": 8, "seed": 2} and calls == []
