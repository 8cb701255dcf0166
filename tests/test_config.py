"""Profiles and config: presets resolve, bad values are named, the notebooks stay clean."""

import json
from pathlib import Path

import pytest

from pco.config import PROFILES, ConfigError, load_config, parse_sequences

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
    from pco.config import for_model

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
    from pco.config import NOT_TRAINING, training_identity

    values = load_config("tiny").to_dict()
    base = training_identity(values)
    assert not set(NOT_TRAINING) & set(base) and {"train", "model", "encoding", "data"} <= set(base)
    for section, key, value in (("robustness", "noise", [0.05]), ("prior", "skips", [1, 4]),
                                ("eval", "icp_voxel_size", 0.5), ("curve", "steps", 7),
                                ("tables", "subnetworks_alone", True)):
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
    from pco.config import MODEL_TRAINING, for_model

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
