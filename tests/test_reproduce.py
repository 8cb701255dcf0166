"""``python -m pco reproduce --profile tiny`` end to end: every table and figure, finite numbers."""

import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from pco.config import PROJECT_ROOT

TABLES = ["table_i", "table_i_paper", "table_ii", "table_ii_paper", "table_iii", "table_iii_paper",
          "kitti_metric", "kitti_metric_paper", "table_ii_runs_translation_subnet",
          "table_ii_runs_flownet_subnet"]
NOTEBOOKS = [f"{p.stem}" for p in sorted((PROJECT_ROOT / "notebooks").glob("0[1-6]-*.ipynb"))]


@pytest.fixture(scope="module")
def results(tmp_path_factory, tiny_root):
    out = tmp_path_factory.mktemp("results")
    proc = subprocess.run([sys.executable, "-m", "pco", "reproduce", "--profile", "tiny",
                           "--results-dir", str(out)], capture_output=True, text=True,
                          cwd=PROJECT_ROOT)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return out / "latest", proc.stdout


def test_every_step_is_reported(results):
    _, stdout = results
    for step in ("[1/8] data", "[2/8] encoded caches", "[4/8] training", "[5/8] evaluation",
                 "[7/8] notebooks", "[8/8] REPORT.md"):
        assert step in stdout
    assert "trainings not finished yet" in stdout  # the time estimate, before training


def test_estimate_times_only_the_runs_asked_for(tiny_root):
    import torch

    from pco.config import load_config
    from pco.report import estimate_seconds

    from pco.training_data import sample_counts

    cfg = load_config("tiny")
    assert estimate_seconds(cfg, torch.device("cpu"), []) == (0.0, {})
    # seconds x samples/s = the samples those runs train on: 2 seeds, reversed + mirrored copies
    samples = sum(sample_counts(cfg, "two_stream", cfg.data.train, 1).values())
    runs = [("two_stream", 0), ("two_stream", 1)]
    seconds, rates = estimate_seconds(cfg, torch.device("cpu"), runs)
    assert list(rates) == ["two_stream"] and rates["two_stream"] > 0
    assert seconds * rates["two_stream"] == pytest.approx(2 * samples * 4 * cfg.train.epochs)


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
    assert all(("(m)" in c) or ("(deg)" in c) for c in df.columns)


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
    assert (folder / "config.yaml").is_file()
