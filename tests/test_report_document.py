"""REPORT.md from small hand-made tables (pco.report.document.write_report), without a run: its
sections in order, the numbers of each table where they belong, the sentences the profile and
the run decide, and the whole text against a committed snapshot (tests/snapshots/), so that a
changed word or number shows up as a diff. After an intended change of the report's wording,
rewrite the snapshot with ``PCO_UPDATE_SNAPSHOTS=1 pytest tests/test_report_document.py`` and
read the diff before committing it."""

from __future__ import annotations

import os
import re
from datetime import datetime
from pathlib import Path

import pandas as pd
import pytest
from test_claims import others, table2

from pco.config.profile import for_model, load_config
from pco.report import document
from pco.results import claims

SNAPSHOTS = Path(__file__).parent / "snapshots"


def frame(rows: dict, index: str = "model") -> pd.DataFrame:
    return pd.DataFrame(rows).T.rename_axis(index)


def hand_made_tables() -> dict[str, pd.DataFrame]:
    """One small table per key write_report reads, each with numbers found nowhere else."""
    t = {
        "table_i": frame({"DeepPCO": {"04: t_rel (m)": 0.1111, "10: t_rel (m)": 0.2222},
                          "mean motion": {"04: t_rel (m)": 0.3333, "10: t_rel (m)": 0.4444}}),
        "table_i_paper": frame({"DeepPCO": {"04: t_rel (m)": 0.0263, "10: t_rel (m)": 0.0428}}),
        "table_i_validation": frame({"DeepPCO": {"val: t_rel (m)": 0.5151,
                                                 "held out: t_rel (m)": 0.5252}}),
        "held_out_drives": frame({"DeepPCO": {"11": 0.6161, "12": 0.6262}}),
        "table_i_unseen_styles": frame({"30": {"DeepPCO t_rel (m)": 0.7171,
                                               "mean motion t_rel (m)": 0.7272,
                                               "DeepPCO bias (%)": -7.5}}, "drive"),
        "speed_bias": frame({"04 first half": {"bias (m)": -0.0808, "bias (%)": -8.0808}},
                            "drive"),
        "test_drive_halves": frame({"04 first half": {"t_rel (m)": 0.9191,
                                                      "forward bias (m)": -0.0909}}, "half"),
        "drives": frame({"04": {"forward (m/frame)": 1.4321, "coverage": 0.8765}}, "sequence"),
        "kitti_metric": frame({"DeepPCO": {"04: t_err (%)": 13.5791},
                               "KISS-ICP": {"04: t_err (%)": 0.4680}}),
        "kitti_metric_paper": frame({"DeepPCO": {"04: t_err (%)": 3.10}, "LOAM": {"04: t_err (%)": 2.32}}),
        "table_ii": frame({"translation_subnet": {"04: t_rel (m)": 0.1212},
                           "flownet_subnet": {"04: t_rel (m)": 0.1313}}),
        "table_ii_paper": frame({"translation_subnet": {"04: t_rel (m)": 0.0241}}),
        "table_ii_runs_translation_subnet": frame({"1": {"04: t_rel (m)": 0.1414}}, "seed"),
        "table_ii_runs_flownet_subnet": frame({"1": {"04: t_rel (m)": 0.1515}}, "seed"),
        "table_iii": frame({"two branches": {"04: t_rel (m)": 0.1616},
                            "one branch": {"04: t_rel (m)": 0.1717}}),
        "table_iii_paper": frame({"two branches": {"04: t_rel (m)": 0.0263}}),
        "claims": claims.claims_table(others(), table2(), ["04", "10"]),
    }
    return t


def beyond() -> dict:
    prior = pd.DataFrame([{"drive": "10", "method": "kiss-icp", "failures": 3, "fps": 7.25}])
    robustness = pd.DataFrame([{"kind": "noise", "level": 0.1, "method": "kiss-icp",
                                "t_rel_m": 0.0314}])
    return {"findings": ["a finding of 07", "a finding of 08"],
            "tables": {"prior": prior, "robustness": robustness}, "figures": []}


@pytest.fixture
def written(tmp_path, monkeypatch):
    """write_report(profile, ...) -> REPORT.md's text, the summary and the clock fixed (the
    summary reads a whole report's tables and has its own tests in test_verdicts.py)."""
    monkeypatch.setattr(document, "summary", lambda out: ["The summary's line."])

    class Clock(datetime):
        @classmethod
        def now(cls, tz=None):
            return datetime(2026, 1, 2, 3, 4)

    monkeypatch.setattr(document, "datetime", Clock)

    def write(profile: str, overrides: dict | None = None, **kwargs) -> str:
        cfg = load_config(profile, overrides or {})
        out = tmp_path / profile
        (out / "figures").mkdir(parents=True)
        (out / "figures" / "trajectories.png").write_bytes(b"")
        path = document.write_report(cfg, out, hand_made_tables(), 12.34, "cpu (2 cores)",
                                     **kwargs)
        assert path == out / "REPORT.md"
        return path.read_text()

    return write


def snapshot(name: str, text: str):
    path = SNAPSHOTS / name
    if os.environ.get("PCO_UPDATE_SNAPSHOTS"):
        path.write_text(text)
    assert path.is_file(), f"no snapshot {path}: run with PCO_UPDATE_SNAPSHOTS=1 once"
    assert text == path.read_text(), f"REPORT.md differs from {path} (see this module's doc)"


def headings(text: str) -> list[str]:
    return re.findall(r"^#+ (.*)$", text, re.M)


def test_quick_report_has_every_section_in_order_and_matches_its_snapshot(written):
    text = written("quick", beyond=beyond(), flownet={"from scratch": ["deeppco", "two_stream"]},
                   reused=(3, 24))
    cfg = load_config("quick")
    assert headings(text) == [
        "DeepPCO reproduction report", "What each model was trained with",
        f"Table I on the {document.validation_name(cfg)} (what the choices are judged on)",
        f"Drives of styles no training drive has ({len(cfg.unseen)}, `data.unseen`)",
        "The speed bias on every scored drive",
        "Table I: per-frame relative pose RMSE on the test sequences",
        "How the test drives differ from the training drives",
        "KITTI devkit metric: DeepPCO vs a conventional LiDAR odometry",
        f"Table II: each sub-network's own output (mean of {len(cfg.train.seeds)} seeds)",
        f"Table III: single-branch vs two-branch heads ({len(cfg.train.seeds)} seeds each)",
        "The paper's three claims, on these runs", "Figures",
        "Beyond the paper (notebooks 07 and 08)", "DeepPCO's pose as KISS-ICP's initial guess",
        "Corruption curves"]
    # the run's own line: profile, size, width, epochs, seeds, total, the reused trainings
    first = text.split("\n\n")[1]
    assert f"Profile `quick` on synthetic KITTI" in first and "device cpu (2 cores)" in first
    assert f"{cfg.encoding.height}x{cfg.encoding.width} panoramic images" in first
    assert f"width {cfg.model.width:g}" in first and f"seeds {cfg.train.seeds}" in first
    assert "total 12.3 min (this command; 3 of 24 trainings" in first
    assert "Generated 2026-01-02 03:04." in first
    # every hand-made number lands in the report, rounded as the tables are (.4f)
    for number in ("0.1111", "0.4444", "0.0263", "0.5151", "0.6262", "0.7171", "-7.5000",
                   "-8.0808", "0.9191", "1.4321", "13.5791", "2.3200", "0.1313", "0.1414",
                   "0.1515", "0.1717", "7.2500", "0.0314"):
        assert number in text, number
    assert "- The summary's line." in text or "The summary's line." in text
    assert "- a finding of 07" in text and "- a finding of 08" in text
    assert "- from scratch: deeppco, two_stream" in text
    assert "![trajectories](figures/trajectories.png)" in text
    # one recipe line per trained model, DeepPCO's epochs and schedule from the profile
    deeppco = next(line for line in text.splitlines() if line.startswith("- `deeppco`:"))
    own = for_model(cfg, "deeppco").train
    assert deeppco.startswith(f"- `deeppco`: {own.epochs} epochs, batch {own.batch_size}")
    assert all(line in text for line in claims.sentences(hand_made_tables()["claims"]))
    snapshot("REPORT-quick.md", text)


def test_a_report_without_held_out_drives_or_beyond_says_less(written):
    text = written("tiny", {"data.held_out": [], "data.unseen": [], "tables.subnetworks_alone": True})
    assert "Beyond the paper" not in text and "FlowNetS, per training" not in text
    assert "this command;" not in text, "nothing reused, nothing said"
    cfg = load_config("tiny")
    assert f"## Table II: each sub-network trained alone (mean of {len(cfg.train.seeds)} seeds)" in text
    assert "as the paper did." in text
    snapshot("REPORT-tiny.md", text)


def test_validation_name_and_epochs_line_follow_the_profile():
    quick = load_config("quick")
    own = for_model(quick, "deeppco").train.epochs
    assert document.epochs_line(quick) == f"DeepPCO {own} epochs, the others {quick.train.epochs}"
    same = load_config("tiny")  # no recipe of its own: one number for all
    assert document.epochs_line(same) == f"{same.train.epochs} epochs"
    tails = load_config("tiny", {"data.held_out": [], "data.val": [], "data.unseen": []})
    assert document.validation_name(tails) == "validation tails"
    assert document.validation_name(load_config("tiny", {"data.held_out": [], "data.val": [],
                                                          "train.val_fraction": 0.0})) == ""


def test_the_recipe_check_line_says_what_the_committed_check_found(monkeypatch):
    """Only a run on Section V-B's recipe gets the line: none committed (bold), the models
    that collapsed (bold, by name) or none collapsed (plain)."""
    from pco.studies import recipe_check

    paper = load_config("paper")
    where = "`docs/results/recipe-check` (`python -m pco recipe-check`)"
    found = {"check": None}
    monkeypatch.setattr(recipe_check, "read_collapsed", lambda folder=None: found["check"])
    assert document.recipe_check_line(paper) == [f"**Recipe check: none committed at {where}.**", ""]
    found["check"] = ["pointnet", "deepvo"]
    assert document.recipe_check_line(paper) == [
        "**Recipe check: under these training settings at quick's size, pointnet, deepvo "
        f"collapsed to a constant prediction ({where}).**", ""]
    found["check"] = []
    assert document.recipe_check_line(paper) == [
        f"Recipe check: under these training settings at quick's size no model collapsed ({where}).",
        ""]
    assert document.recipe_check_line(load_config("tiny")) == []  # not the paper's recipe


def test_what_the_epoch_is_chosen_on_is_named_in_the_headings_and_table_ii():
    quick = load_config("quick")
    assert document.validation_name(quick) == f"{len(quick.held_out) + 2} held-out drives"
    assert document.validation_name(load_config("quick", {"data.held_out": []})) == (
        "held-out drives 08 and 09")
    joint = {"tables.subnetworks_alone": False, "data.held_out": [], "data.unseen": []}
    last = load_config("tiny", {**joint, "data.val": [], "train.val_fraction": 0.0})
    assert "validation loss (none here: the last epoch), and on a GPU" in "".join(
        document.table_ii_text(last))
    tails = load_config("tiny", {**joint, "data.val": [], "train.val_fraction": 0.1})
    assert "validation loss (validation tails), and on a GPU" in "".join(
        document.table_ii_text(tails))


def test_the_run_line_names_real_kitti_and_says_nothing_of_no_reuse(written, monkeypatch):
    """The data named by the profile (real KITTI where kitti_root is set), no reuse sentence
    when no training was reused, and the verdicts read from the run's own folder."""
    monkeypatch.setattr(document, "summary", lambda out: [f"Read from {out.name}."])
    text = written("tiny", {"data.kitti_root": "/nowhere/kitti"}, reused=(0, 5))
    first = text.split("\n\n")[1]
    assert first.startswith("Profile `tiny` on real KITTI at `/nowhere/kitti`;")
    assert "this command;" not in first and "total 12.3 min." in first
    assert "Read from tiny." in text
