"""What the ``paper`` profile runs: Section V-B, and every behaviour beyond it named."""

from __future__ import annotations

import re

import pytest
import torch

from pco.config.profile import PROJECT_ROOT, for_model, load_config

#: Section V-B as the paper profile must run it (the suite's additions off)
SECTION_V_B = {
    "epochs": 30, "batch_size": 8, "lr": 1e-4, "lr_step": 10, "lr_gamma": 0.5,
    "lr_schedule": "step", "betas": [0.9, 0.999], "k": 100.0,
    "dropout": None, "reverse_aug": False, "mirror_aug": False, "skips": [1],
    "skips_in_range": False, "yaw_aug": 0.0, "scale_aug": 0.0, "speed_balance": 0.0,
    "weight_decay": 0.0, "val_fraction": 0.0, "standardize": False, "corruption_aug": [],
    "flownet_weights": None,
}
#: the paper profile's settings that are not Section V-B's and docs/recipe.md names
BEYOND = {"amp": True, "seeds": [0, 1, 2, 3, 4], "num_workers": 4, "seed": 0,
          "corruption_fraction": 0.5}


def test_the_paper_profile_trains_section_v_b_and_only_the_named_additions():
    cfg = load_config("paper")
    assert cfg.train.__dict__ == {**SECTION_V_B, **BEYOND}
    assert cfg.model.width == 1.0 and cfg.recipes == {}
    assert cfg.data.val == [] and len(cfg.data.train) == 9  # the paper's split, nothing held out
    assert (cfg.encoding.height, cfg.encoding.width) == (64, 1800)
    from pco.evaluation import experiments as ex

    for model in (*ex.TABLE_I_MODELS, *ex.TABLE_III_MODELS):  # no recipe changes any of them
        assert for_model(cfg, model).train.__dict__ == cfg.train.__dict__, model
    # the augmented model of notebook 08 is the one defined by its training
    assert for_model(cfg, "deeppco_augmented").train.corruption_aug


def _additions_table() -> str:
    text = (PROJECT_ROOT / "docs" / "recipe.md").read_text()
    start = text.index("\n## What `paper` does beyond Section V-B")
    end = text.find("\n#", start + 10)
    return text[start:end if end > 0 else None]


@pytest.mark.parametrize("behaviour", [
    "float16 autocast", "GradScaler", "bfloat16 autocast", "channels_last", "cudnn.benchmark",
    "fused Adam", "initialisation", "deeppco_augmented", "notebooks 07 and 08"])
def test_the_recipe_page_lists_every_behaviour_beyond_section_v_b(behaviour):
    rows = [line for line in _additions_table().splitlines() if line.startswith("| ")]
    assert any(behaviour in row for row in rows[2:]), behaviour
    row = next(r for r in rows[2:] if behaviour in r)
    assert len([c for c in row.split("|") if c.strip()]) >= 3  # what, where, why


def test_train_amp_false_trains_in_float32_and_the_plan_says_so():
    from pco.report.plan import time_model
    from pco.training.train import mixed_precision, precision_name

    cpu = torch.device("cpu")
    off = load_config("tiny", {"train.amp": False})
    assert time_model(off, "deeppco", cpu)[1] == "float32"
    on = load_config("tiny")
    from pco.models import build

    expected = precision_name(mixed_precision(cpu, build("deeppco", (2, 16, 256))))
    assert time_model(on, "deeppco", cpu)[1] == expected
    assert re.fullmatch(r"float32|bfloat16", expected)


def test_flownet_weights_come_from_the_environment_and_are_checked_first(tmp_path, monkeypatch):
    from pco.config.profile import ConfigError

    weights = tmp_path / "flownets_EPE1.951.pth.tar"
    weights.write_bytes(b"checked when loaded")
    monkeypatch.setenv("PCO_FLOWNET_WEIGHTS", str(weights))
    assert load_config("paper").train.flownet_weights == str(weights)
    with pytest.raises(ConfigError, match=r"fits only the exact network \(model.width 1\).*0.25"):
        load_config("quick")
    monkeypatch.setenv("PCO_FLOWNET_WEIGHTS", str(tmp_path / "absent.pth.tar"))
    with pytest.raises(ConfigError, match="train.flownet_weights: no such file .*absent.pth.tar"):
        load_config("paper")


def test_reproduce_passes_flownet_weights_on_and_refuses_a_missing_file(tmp_path, monkeypatch,
                                                                         capsys):
    import os

    from pco.cli import reproduce as cli

    monkeypatch.delenv("PCO_FLOWNET_WEIGHTS", raising=False)
    assert cli.main(["--profile", "paper", "--dry-run", "--flownet-weights",
                     str(tmp_path / "absent.pth.tar")]) == 2
    assert "absent.pth.tar: no such file" in capsys.readouterr().err
    assert "PCO_FLOWNET_WEIGHTS" not in os.environ
    makefile = (PROJECT_ROOT / "Makefile").read_text()
    # both make reproduce and make dry-run pass FLOWNET on
    assert makefile.count("$(if $(FLOWNET),--flownet-weights $(FLOWNET))") == 2


def test_the_plan_counts_the_trainings_tables_ii_and_iii_need():
    from pco.report.plan import planned_runs

    quick = planned_runs(load_config("quick"))
    count = lambda runs, m: sorted(s for name, s in runs if name == m)  # noqa: E731
    assert count(quick, "deeppco") == [0, 1, 2]
    assert count(quick, "deeppco_single_branch") == [0, 1, 2]  # Table III: 3 against 3
    assert count(quick, "translation_subnet") == count(quick, "flownet_subnet") == []  # heads
    paper = planned_runs(load_config("paper"))
    for model in ("deeppco", "deeppco_single_branch", "translation_subnet", "flownet_subnet"):
        assert count(paper, model) == [0, 1, 2, 3, 4], model
    assert len(paper) == len(set(paper)) == 5 * 4 + 5 + 1  # + the other Table I models, 08's


def _plan(cfg, weights):
    from pco.models import flownet_start
    from pco.report.plan import Plan, Training

    trainings = [Training(m, 0, 30, 100, "train", "float16", 50.0, 10,
                          flownet_start(m, weights)) for m in ("deeppco", "two_stream")]
    return Plan(cfg, "a GPU", trainings, {"runs": 1}, 0, 2**40)


def test_the_first_screen_says_what_flownets_starts_from_and_asks_before_scratch(tmp_path,
                                                                                 monkeypatch):
    import hashlib

    monkeypatch.delenv("PCO_FLOWNET_WEIGHTS", raising=False)
    paper = _plan(load_config("paper"), None)
    screen = paper.first_screen()
    assert ("FlowNetS: from scratch (no weights given: the paper starts from pretrained "
            "FlowNet): deeppco 0") in screen
    assert "two_stream 0" not in screen.split("FlowNetS: from scratch")[1]  # no FlowNetS
    assert paper.needs_asking() and "1 training start FlowNetS from scratch" in \
        paper.questions()[0]
    weights = tmp_path / "flownets_EPE1.951.pth.tar"
    weights.write_bytes(b"weights")
    cfg = load_config("paper", {"train.flownet_weights": str(weights)})
    pretrained = _plan(cfg, str(weights))
    digest = hashlib.sha256(b"weights").hexdigest()[:16]
    assert (f"FlowNetS: pretrained from {weights} (sha256 {digest}): deeppco 0"
            in pretrained.first_screen())
    assert not pretrained.needs_asking()
    # reduced widths cannot take pretrained weights: from scratch is no question there
    assert not _plan(load_config("quick"), None).needs_asking()


def test_paper_without_weights_asks_on_a_terminal_and_yes_goes_on(monkeypatch, capsys):
    import io

    from pco.report.pipeline import go_ahead
    from pco.report.plan import PlanError

    monkeypatch.delenv("PCO_FLOWNET_WEIGHTS", raising=False)
    plan = _plan(load_config("paper"), None)
    asked = []

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    monkeypatch.setattr("sys.stdin", Terminal())
    monkeypatch.setattr("builtins.input", lambda q: asked.append(q) or "n")
    with pytest.raises(PlanError, match="answered no"):
        go_ahead(plan, dry_run=False, yes=False)
    assert "start FlowNetS from scratch" in asked[0] and asked[0].endswith("go on? [y/N] ")
    assert go_ahead(plan, dry_run=False, yes=True) and len(asked) == 1  # --yes: no question
    assert "FlowNetS: from scratch" in capsys.readouterr().out  # on the first screen
