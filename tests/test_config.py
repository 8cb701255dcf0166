"""Profiles and config: presets resolve, bad values are named, the notebooks stay clean."""

import json
from pathlib import Path

import pytest

from pco.config.profile import PROFILES, ConfigError, load_config, parse_sequences

NOTEBOOKS = sorted((Path(__file__).parents[1] / "notebooks").glob("*.ipynb"))


@pytest.mark.parametrize("name", PROFILES)
def test_profiles_resolve_to_the_papers_split(name):
    cfg = load_config(name)
    assert cfg.name == name
    assert cfg.data.test == ["04", "10"]
    assert cfg.train.k == 100.0 and cfg.train.betas == [0.9, 0.999]


def test_paper_profile_is_the_papers_settings():
    cfg = load_config("paper")
    e, t = cfg.encoding, cfg.train
    assert (e.height, e.width, e.fov_up, e.fov_down) == (64, 1800, 2.0, -24.9)
    assert (t.epochs, t.batch_size, t.lr, t.lr_step, t.lr_gamma) == (30, 8, 1e-4, 10, 0.5)
    assert cfg.data.train == ["00", "01", "02", "03", "05", "06", "07", "08", "09"]
    # Section V-B and nothing more: none of the suite's additions, the exact networks
    assert (t.reverse_aug, t.mirror_aug, t.standardize, t.dropout, t.val_fraction) == \
        (False, False, False, None, 0.0)
    assert cfg.model.width == 1.0 and cfg.recipes == {} and len(t.seeds) == 5


@pytest.mark.parametrize("name", ["quick", "tiny"])
def test_quick_and_tiny_switch_the_additions_on(name):
    t = load_config(name).train
    assert t.reverse_aug and t.mirror_aug and t.standardize and t.val_fraction > 0
    assert load_config(name).model.width < 1.0


def test_quick_trains_deeppco_with_three_seeds():
    assert load_config("quick").train.seeds == [0, 1, 2]


def test_a_recipe_replaces_train_settings_for_its_model_only():
    from pco.config.profile import for_model

    cfg = load_config("tiny", {"recipes": {"two_stream": {"reverse_aug": False, "epochs": 5}}})
    two = for_model(cfg, "two_stream")
    assert (two.train.reverse_aug, two.train.epochs) == (False, 5)
    assert for_model(cfg, "deeppco") is cfg and cfg.train.reverse_aug and cfg.train.epochs == 2
    assert for_model(two, "two_stream").to_dict() == two.to_dict()  # a saved config resolves to itself
    # dotted overrides merge into one model's recipe
    cfg = load_config("tiny", {"recipes.two_stream.epochs": 3, "recipes.pointnet.lr": 1e-3})
    assert cfg.recipes == {"two_stream": {"epochs": 3}, "pointnet": {"lr": 1e-3}}


def test_recipe_errors_name_the_model_or_setting():
    with pytest.raises(ConfigError, match=r"recipes.twostream: no such model"):
        load_config("tiny", {"recipes": {"twostream": {"epochs": 3}}})
    with pytest.raises(ConfigError, match=r"recipes.two_stream: unknown setting 'epoch'"):
        load_config("tiny", {"recipes": {"two_stream": {"epoch": 3}}})
    with pytest.raises(ConfigError, match=r"model.width must be positive"):
        load_config("tiny", {"model.width": 0})
    from pco.config.profile import for_model

    cfg = load_config("tiny")
    cfg.recipes = {"two_stream": {"epoch": 3}}  # set after loading: for_model names it too
    with pytest.raises(ConfigError, match=r"^recipes.two_stream: unknown setting 'epoch'"):
        for_model(cfg, "two_stream")


def test_environment_selects_profile_and_real_kitti(monkeypatch, tmp_path):
    monkeypatch.setenv("PCO_PROFILE", "paper")
    monkeypatch.setenv("PCO_KITTI_ROOT", str(tmp_path))
    cfg = load_config()
    assert cfg.name == "paper" and cfg.uses_real_kitti and cfg.data_root == tmp_path


def test_overrides_and_their_errors():
    assert load_config("tiny", {"train.epochs": 5}).train.epochs == 5
    with pytest.raises(ConfigError, match=r"override.train: unknown setting 'epoch'"):
        load_config("tiny", {"train.epoch": 5})
    with pytest.raises(ConfigError, match=r"override.train.lr: expected a number, got 'fast'"):
        load_config("tiny", {"train.lr": "fast"})
    with pytest.raises(ConfigError, match=r"override.train.epochs: expected an integer"):
        load_config("tiny", {"train.epochs": 2.5})
    with pytest.raises(ConfigError, match=r"fov_up must be above"):
        load_config("tiny", {"encoding.fov_up": -30.0})
    with pytest.raises(ConfigError, match=r"profile 'huge': no file"):
        load_config("huge")


def test_bad_profile_file_is_named(tmp_path):
    bad = tmp_path / "mine.yaml"
    bad.write_text("train:\n  batch_size: -1\n")
    with pytest.raises(ConfigError, match=r"train.epochs and train.batch_size must be >= 1"):
        load_config(str(bad))
    bad.write_text("train: [1, 2\n")
    with pytest.raises(ConfigError, match=r"mine.yaml: not valid YAML"):
        load_config(str(bad))


def test_parse_sequences():
    assert parse_sequences("00-03,05") == ["00", "01", "02", "03", "05"]
    assert parse_sequences("4,10") == ["04", "10"]
    with pytest.raises(ConfigError, match=r"bad range '05-03'"):
        parse_sequences("05-03")


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebooks_are_committed_without_outputs(path):
    nb = json.loads(path.read_text())
    code = [c for c in nb["cells"] if c["cell_type"] == "code"]
    assert code, f"{path.name} has no code cells"
    dirty = [i for i, c in enumerate(code) if c.get("outputs") or c.get("execution_count")]
    assert not dirty, f"{path.name}: code cells {dirty} hold outputs (strip them before committing)"
    assert "pco.setup_notebook()" in "".join(code[0]["source"]), f"{path.name}: first cell must set up"


def test_the_training_identity_changes_with_training_settings_only():
    from pco.config.profile import NOT_TRAINING, training_identity

    values = load_config("tiny").to_dict()
    base = training_identity(values)
    assert not set(NOT_TRAINING) & set(base) and {"train", "model", "encoding", "data"} <= set(base)
    for section, key, value in (("robustness", "noise", [0.05]), ("prior", "skips", [1, 4]),
                                ("eval", "icp_voxel_size", 0.5), ("curve", "steps", 7),
                                ("tables", "subnetworks_alone", True),
                                ("data", "held_out", ["11"])):  # scored on, never trained on
        changed = {**values, section: {**values[section], key: value}}
        assert training_identity(changed) == base, section  # a study level: no retraining
    for section, key, value in (("train", "lr", 2e-4), ("model", "width", 0.5),
                                ("encoding", "height", 8), ("data", "frames", 31)):
        changed = {**values, section: {**values[section], key: value}}
        assert training_identity(changed)[section][key] == value, section
        assert training_identity(changed) != base, section
    # a run saved before a setting existed reads it at its default
    old = {**values, "train": {k: v for k, v in values["train"].items() if k != "corruption_fraction"}}
    assert training_identity(old)["train"]["corruption_fraction"] == 0.5


def test_a_recipe_overrides_a_model_defined_by_its_training():
    from pco.config.profile import MODEL_TRAINING, for_model

    cfg = load_config("tiny")
    assert for_model(cfg, "deeppco_augmented").train.corruption_aug == \
        MODEL_TRAINING["deeppco_augmented"]["corruption_aug"]
    assert cfg.train.corruption_aug == []  # the others train on clean scans
    mine = load_config("tiny", {"recipes": {"deeppco_augmented": {"corruption_aug": ["fog-30"],
                                                                  "corruption_fraction": 0.25}}})
    aug = for_model(mine, "deeppco_augmented")
    assert (aug.train.corruption_aug, aug.train.corruption_fraction) == (["fog-30"], 0.25)
    assert for_model(aug, "deeppco_augmented").to_dict() == aug.to_dict()
    with pytest.raises(ConfigError, match=r"train.corruption_aug: corruption 'smoke': unknown"):
        load_config("tiny", {"train.corruption_aug": ["smoke-1"]})


CURVE = "curve.steps, curve.seeds and curve.pairs must be given and positive"


HELD_OUT = ("data.held_out: sequence numbers, with data.val \\(which picks the epoch\\), "
            "sharing no drive with it, data.train or data.test")


@pytest.mark.parametrize("override,message", [
    ({"encoding.height": 0}, "encoding.height/width must be positive"),
    ({"encoding.width": 0}, "encoding.height/width must be positive"),
    ({"encoding.fov_up": -24.9, "encoding.fov_down": -24.9},
     "encoding.fov_up must be above encoding.fov_down"),
    ({"encoding.max_range": 0.0}, "encoding.max_range must be positive"),
    ({"encoding.normalization": "log"}, "encoding.normalization: inverse|linear"),
    ({"encoding.pointnet_sampling": "grid"}, "encoding.pointnet_sampling: random|fps"),
    ({"encoding.grid_size": [8, 8]}, "encoding.grid_size needs 3 numbers"),
    ({"encoding.grid_extent": [-1.0, 1.0, -1.0, 1.0, 0.0]}, "encoding.grid_extent needs 6 numbers"),
    ({"train.epochs": 0}, "train.epochs and train.batch_size must be >= 1"),
    ({"train.batch_size": 0}, "train.epochs and train.batch_size must be >= 1"),
    ({"train.lr": 0.0}, "train.lr must be positive"),
    ({"train.dropout": 1.0}, r"train.dropout must be empty or in \[0, 1\)"),
    ({"train.dropout": -0.1}, r"train.dropout must be empty or in \[0, 1\)"),
    ({"train.dropout": "high"}, r"override.train.dropout: expected a number, got 'high'"),
    ({"train.val_fraction": 1.0}, r"train.val_fraction must be in \[0, 1\)"),
    ({"train.val_fraction": -0.1}, r"train.val_fraction must be in \[0, 1\)"),
    ({"train.corruption_fraction": 0.0}, r"train.corruption_fraction must be in \(0, 1\]"),
    ({"train.corruption_fraction": 1.5}, r"train.corruption_fraction must be in \(0, 1\]"),
    ({"data.frames": 1}, r"data.frames must be at least 2 \(a pair\)"),
    ({"data.train": ["05"]}, "data.train must be a subset of data.sequences"),
    ({"data.test": ["05"]}, "data.test must be a subset of data.sequences"),
    ({"eval.segment_lengths": [5.0, 0.0]}, "eval.segment_lengths must be positive"),
    ({"sensor.beams": 0}, "sensor.beams/azimuth_steps"),
    ({"sensor.azimuth_steps": 7}, "sensor.beams/azimuth_steps"),
    ({"curve.steps": 0}, CURVE),
    ({"curve.seeds": []}, CURVE),
    ({"curve.pairs": []}, CURVE),
    ({"curve.pairs": [8, 0]}, CURVE),
    ({"curve.held_out": ["04"]}, r"curve.held_out and curve.train must not hold a test drive \(data.test\)"),
    ({"curve.train": ["10"]}, r"curve.held_out and curve.train must not hold a test drive \(data.test\)"),
    ({"train.flownet_weights": "/no/such/flownets.pth"},
     "train.flownet_weights: no such file /no/such/flownets.pth"),
    ({"train.lr_schedule": "linear"}, r"train.lr_schedule: step\|cosine"),
    ({"train.yaw_aug": 180.5}, r"train.yaw_aug must be in \[0, 180\] degrees"),
    ({"train.yaw_aug": -1.0}, r"train.yaw_aug must be in \[0, 180\] degrees"),
    ({"train.scale_aug": -0.1}, r"train.scale_aug must be in \[0, 1\] \(a log scale factor\)"),
    ({"train.scale_aug": 1.5}, r"train.scale_aug must be in \[0, 1\] \(a log scale factor\)"),
    ({"encoding.depth_dtype": "float32"}, r"encoding.depth_dtype: uint8\|float16"),
    ({"train.skips": []}, "train.skips must be distinct integers >= 1"),
    ({"train.skips": [0, 1]}, "train.skips must be distinct integers >= 1"),
    ({"train.skips": [1, 1]}, "train.skips must be distinct integers >= 1"),
    ({"train.skips": [1, 2.5]}, "train.skips must be distinct integers >= 1"),
    ({"data.val": ["05"]}, "data.val must be a subset of data.sequences"),
    ({"data.val": ["00"]}, "data.val must share no drive with data.train or data.test"),
    ({"data.val": ["04"]}, "data.val must share no drive with data.train or data.test"),
    ({"data.val": ["00", "04", "10"]},  # every drive: a subset, but not a held-out one
     "data.val must share no drive with data.train or data.test"),
    ({"data.held_out": ["11"]}, HELD_OUT),  # tiny has no data.val
    ({"data.sequences": ["00", "04", "08", "10"], "data.val": ["08"], "data.held_out": ["08"]},
     HELD_OUT),
    ({"data.sequences": ["00", "04", "08", "10"], "data.val": ["08"], "data.held_out": ["04"]},
     HELD_OUT),
    ({"data.sequences": ["00", "04", "08", "10"], "data.val": ["08"], "data.held_out": ["1a"]},
     HELD_OUT),
    ({"model.width": 0}, "model.width must be positive"),
    ({"prior.fit": "overlap"}, r"prior.fit: inliers\|cost"),
    ({"prior.margin": -0.01}, "prior.trigger and prior.margin must be >= 0"),
    ({"prior.trigger": -1.0}, "prior.trigger and prior.margin must be >= 0"),
    ({"train.amp": 1}, r"override.train.amp: expected true/false, got 1"),
    ({"train.epochs": True}, r"override.train.epochs: expected a number, got True"),
    ({"train.betas": 0.9}, r"override.train.betas: expected a list, got 0.9"),
    ({"data.frames": "30"}, r"override.data.frames: expected a number, got '30'"),
    ({"encoding.normalization": 1}, r"override.encoding.normalization: expected text, got 1"),
    ({"train.dropout": [0.1]}, r"override.train.dropout: expected a number, got \[0.1\]"),
    ({"encoding": 3}, r"override.encoding: expected a mapping, got 3"),
    ({"recipes": ["two_stream"]}, r"override.recipes: expected a mapping, got \['two_stream'\]"),
    ({"recipes": {"two_stream": 3}},
     r"override.recipes.two_stream: expected a mapping of train settings, got 3"),
    ({"data.synthetic_root": True}, r"override.data.synthetic_root: expected a number, got True"),
    ({"data.synthetic_root": [1]}, r"override.data.synthetic_root: expected a number, got \[1\]"),
])
def test_every_bad_setting_is_named(override, message):
    with pytest.raises(ConfigError, match=rf"^(profile 'tiny': )?{message}$"):
        load_config("tiny", override)


@pytest.mark.parametrize("override", [
    {"encoding.height": 1, "encoding.width": 1}, {"encoding.fov_up": -24.8, "encoding.fov_down": -24.9},
    {"encoding.max_range": 0.5}, {"encoding.normalization": "linear"},
    {"encoding.pointnet_sampling": "fps"}, {"train.epochs": 1, "train.batch_size": 1},
    {"train.lr": 1e-9}, {"train.dropout": 0.0}, {"train.dropout": 0.99}, {"train.dropout": None},
    {"train.val_fraction": 0.0}, {"train.corruption_fraction": 1.0}, {"data.frames": 2},
    {"sensor.beams": 1, "sensor.azimuth_steps": 8}, {"curve.steps": 1, "curve.pairs": [1]},
    {"data.test": ["04"], "curve.held_out": ["10"]}, {"eval.segment_lengths": [0.5]},
    {"data.train": ["00", "04", "10"]},  # every drive: a subset too
    {"train.lr_schedule": "cosine"}, {"train.yaw_aug": 0.0}, {"train.yaw_aug": 180.0},
    {"train.scale_aug": 0.0}, {"train.scale_aug": 1.0}, {"encoding.depth_dtype": "float16"},
    {"train.skips": [1, 3]}, {"train.skips": [2]},
    {"data.sequences": ["00", "04", "08", "10"], "data.val": ["08"]},
    {"data.test": ["00", "04", "10"], "curve.train": [], "curve.held_out": ["01"]}])
def test_the_edge_of_every_range_is_allowed(override):
    cfg = load_config("tiny", override)
    for key, value in override.items():
        section, name = key.split(".")
        assert getattr(getattr(cfg, section), name) == value


def test_pretrained_weights_need_the_exact_network(tmp_path, monkeypatch):
    weights = tmp_path / "flownets.pth"
    weights.write_bytes(b"w")
    with pytest.raises(ConfigError, match=r"profile 'tiny': train.flownet_weights: pretrained "
                       r"FlowNetS fits only the exact network \(model.width 1\), this profile "
                       r"has model.width 0.25"):
        load_config("tiny", {"train.flownet_weights": str(weights)})
    monkeypatch.setenv("PCO_FLOWNET_WEIGHTS", str(weights))
    cfg = load_config("tiny", {"model.width": 1.0})
    assert cfg.train.flownet_weights == str(weights)


def test_a_profile_file_names_itself_and_reads_sequence_numbers(tmp_path):
    mine = tmp_path / "mine.yml"
    mine.write_text("data:\n  sequences: [0, 4, 10]\n  test: [4, 10]\n  train: [0]\n"
                    "curve:\n  held_out: ['01']\n  train: ['00']\n  pairs: [8]\n  seeds: [0]\n")
    cfg = load_config(str(mine))
    assert cfg.name == "mine" and cfg.data.sequences == ["00", "04", "10"]
    assert cfg.data.test == ["04", "10"] and cfg.train.seeds == [0, 1, 2, 3, 4]  # no "0"-padding
    mine.write_text("name: other\n" + mine.read_text())
    assert load_config(str(mine)).name == "other"
    mine.write_text("name: 2026\n" + mine.read_text().split("\n", 1)[1])
    assert load_config(str(mine)).name == "2026"  # a number names it too
    mine.write_text("- a list\n")
    with pytest.raises(ConfigError, match=r"mine.yml: expected a mapping at the top level"):
        load_config(str(mine))
    mine.write_text("")
    assert load_config(str(mine)).name == "mine"  # an empty profile: the paper's defaults


def test_where_data_runs_and_caches_go(tmp_path, monkeypatch):
    from pco.config.profile import PROJECT_ROOT, relative_path, work_root

    monkeypatch.delenv("PCO_HOME", raising=False)
    monkeypatch.delenv("PCO_KITTI_ROOT", raising=False)
    assert work_root() == PROJECT_ROOT
    monkeypatch.setenv("PCO_HOME", str(tmp_path))
    cfg = load_config("tiny")
    assert cfg.data_root == tmp_path / "data" / "synthetic-tiny" and not cfg.uses_real_kitti
    assert (cfg.cache_dir, cfg.runs_dir, cfg.results_dir) == (
        tmp_path / "cache", tmp_path / "runs", tmp_path / "results")
    assert load_config("tiny", {"data.synthetic_root": "/elsewhere"}).data_root == \
        Path("/elsewhere")
    assert relative_path(tmp_path / "data" / "x.bin") == "data/x.bin"
    assert relative_path(PROJECT_ROOT / "README.md") == "README.md"
    assert relative_path("/somewhere/else") == "/somewhere/else"
    assert cfg.to_dict()["data"]["frames"] == 30


def test_parse_sequences_skips_empty_parts_and_names_bad_ones():
    assert parse_sequences(" 3, ,07-08 ") == ["03", "07", "08"]
    with pytest.raises(ConfigError, match=r"sequences: 'x1' is not a sequence number"):
        parse_sequences("00,x1")
    with pytest.raises(ConfigError, match=r"bad range '0a-03'"):
        parse_sequences("0a-03")
    assert parse_sequences("03-03") == ["03"]
    assert load_config("tiny", {"data.test": [4]}).data.test == ["04"]  # an override's numbers too


def test_recipes_merge_per_model_and_the_settings_after_them_still_apply(tmp_path):
    mine = tmp_path / "mine.yaml"
    mine.write_text((Path(__file__).parents[1] / "pco" / "config" / "profiles" / "tiny.yaml").read_text()
                    + "recipes:\n  two_stream: {epochs: 3}\n")
    cfg = load_config(str(mine), {"recipes": {"two_stream": {"lr": 1e-3}}, "train": {"epochs": 4}})
    assert cfg.recipes["two_stream"] == {"epochs": 3, "lr": 1e-3} and cfg.train.epochs == 4
    mine.write_text("train:\n  epoch: 3\n")
    with pytest.raises(ConfigError, match=r"^mine.yaml.train: unknown setting 'epoch' \(known: "
                       r"epochs, batch_size, lr, "):
        load_config(str(mine))
    with pytest.raises(ConfigError, match=r"^run config.train: unknown setting 'epoch'"):
        from pco.config.profile import training_identity

        training_identity({"train": {"epoch": 3}})
    with pytest.raises(ConfigError, match=r"^profile 'huge': no file .*huge.yaml \(profiles: "
                       r"tiny, quick, paper, or a .yaml path\)$"):
        load_config("huge")
    with pytest.raises(ConfigError, match=r"recipes.twostream: no such model \(known: deeppco, "
                       r"translation_subnet, "):
        load_config("tiny", {"recipes": {"twostream": {"epochs": 3}}})
    with pytest.raises(ConfigError, match=r"^sequences: bad range '00-03-05'"):
        parse_sequences("00-03-05")


def test_a_profile_validates_on_held_out_drives_or_tails():
    assert load_config("tiny").validates  # tiny's tails
    assert not load_config("tiny", {"train.val_fraction": 0.0}).validates
    assert load_config("tiny", {"train.val_fraction": 0.0, "data.sequences": ["00", "04", "08", "10"],
                                "data.val": ["08"]}).validates


def test_the_held_out_drives_are_generated_beside_kittis_and_only_where_they_exist(monkeypatch):
    monkeypatch.delenv("PCO_KITTI_ROOT", raising=False)
    cfg = load_config("quick")
    assert cfg.held_out == ["11", "12", "13", "14", "16", "17", "18"]
    assert cfg.unseen == [str(i) for i in range(30, 36)]  # drawn styles (pco.data.styles)
    twice = ["22", "23", "24", "25", "27", "28", "29"]  # each training style's street again
    assert cfg.drives == [f"{i:02d}" for i in range(11)] + twice + cfg.held_out + cfg.unseen
    assert cfg.data.train == ["00", "01", "02", "03", "05", "06", "07"] + twice
    assert not set(cfg.held_out + cfg.unseen) & {*cfg.data.train, *cfg.data.val, *cfg.data.test}
    monkeypatch.setenv("PCO_KITTI_ROOT", "/nonexistent/kitti")  # no ground truth past 10
    real = load_config("quick", {"data.held_out": ["11", "10"], "data.test": ["04"]})
    assert real.held_out == ["10"] and real.drives == [f"{i:02d}" for i in range(11)]
    assert real.data.train == ["00", "01", "02", "03", "05", "06", "07"]
    assert real.unseen == []  # the drawn styles are the synthetic world's alone


def test_unseen_drives_are_drawn_style_ids_held_out_beside_data_val():
    cfg = load_config("quick", {"data.unseen": ["30", "31"]})
    assert cfg.unseen == ["30", "31"] and cfg.drives[-2:] == ["30", "31"]
    for bad in (["29"], ["3x"], ["31", "08"], ["31", "11"]):  # 08: data.val, 11: held_out
        with pytest.raises(ConfigError, match=r"data.unseen: drawn styles' sequence numbers"):
            load_config("quick", {"data.unseen": bad})
    with pytest.raises(ConfigError, match=r"data.unseen"):  # nothing to pick the epoch on
        load_config("tiny", {"data.unseen": ["30"]})
    kitti = load_config("quick", {"data.unseen": ["30"], "data.kitti_root": "/nowhere"})
    assert kitti.unseen == [] and "30" not in kitti.drives  # real KITTI has no drawn styles


def test_train_speeds_is_a_band_of_two_rising_positive_speeds():
    assert load_config("quick", {"data.train_speeds": [0.3, 2.5]}).data.train_speeds == [0.3, 2.5]
    assert load_config("quick", {"data.train_speeds": [1, 2]}).data.train_speeds == [1, 2]
    for bad in ([2.5, 0.3], [0.0, 1.0], [1.0], ["slow", "fast"]):
        with pytest.raises(ConfigError, match=r"data.train_speeds: empty or \[low, high\]"):
            load_config("quick", {"data.train_speeds": bad})
