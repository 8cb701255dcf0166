"""``python -m pco reproduce``: every table and figure of the paper in one results folder.

The steps, each printed as one line (long ones with a progress bar)::

    data -> encoded caches -> time estimate -> every training the tables need
         -> evaluation (+ KISS-ICP, mean-motion predictor) -> tables and figures
         -> notebooks 01-06 executed headless -> REPORT.md

``results/<timestamp>/`` (+ ``results/latest``) holds ``REPORT.md`` (our tables beside
the paper's), ``tables/*.md|csv``, ``figures/*.png``, ``notebooks/*.ipynb|html`` and the
resolved ``config.yaml``. Finished runs and caches are reused (``pco.experiments``),
so a rerun after an interruption continues; ``--fresh`` starts over. Each notebook
runs in a fresh kernel with the chosen profile, exactly as a reader would run it.
"""

from __future__ import annotations

import copy
import os
import sys
import time
from datetime import datetime
from pathlib import Path

from pco.config import PROJECT_ROOT
from pco.plan import relative_path as _relative

NOTEBOOKS_DIR = PROJECT_ROOT / "notebooks"


class NotebookError(RuntimeError):
    """A notebook failed while executing; the message names it and the failing cell."""


class PublishError(RuntimeError):
    """A report cannot be published: the README has no results block to rewrite."""


def course_notebooks(first: int = 0, last: int = 99) -> list[Path]:
    """The ordered notebooks ``NN-name.ipynb`` with first <= NN <= last."""
    return [p for p in sorted(NOTEBOOKS_DIR.glob("[0-9][0-9]-*.ipynb"))
            if first <= int(p.name[:2]) <= last]


def execute_notebook(path: Path, out_dir: Path, profile: str, timeout: int = 3600,
                     env: dict[str, str] | None = None) -> Path:
    """Run one notebook with ``PCO_PROFILE=profile``; write ``out_dir/NAME.ipynb`` and ``.html``."""
    import nbformat
    from nbclient import NotebookClient
    from nbclient.exceptions import CellExecutionError
    from nbconvert import HTMLExporter

    nb = nbformat.read(path, as_version=4)
    saved = {k: os.environ.get(k) for k in ("PCO_PROFILE", "PCO_STATIC_PLOTS", "MPLBACKEND")}
    # the kernel inherits this process's environment: a profile and static 3-D views for
    # files; no MPLBACKEND, so that the kernel keeps its inline backend and figures show
    os.environ.pop("MPLBACKEND", None)
    os.environ.update({"PCO_PROFILE": profile, "PCO_STATIC_PLOTS": "1", **(env or {})})
    try:
        client = NotebookClient(nb, timeout=timeout, kernel_name="python3",
                                resources={"metadata": {"path": str(path.parent)}})
        client.execute()
    except CellExecutionError as exc:
        raise NotebookError(f"notebook {path.name} failed:\n{str(exc)[-2000:]}") from None
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    out_dir.mkdir(parents=True, exist_ok=True)
    target = out_dir / path.name
    tmp = target.with_name(f".{target.name}.tmp")
    nbformat.write(nb, tmp)
    os.replace(tmp, target)
    html, _ = HTMLExporter().from_notebook_node(nb)
    tmp_html = target.with_name(f".{target.stem}.html.tmp")
    tmp_html.write_text(html)
    os.replace(tmp_html, target.with_suffix(".html"))
    return target


# --- the reproduction ---------------------------------------------------------------------

def notebook_times(folder: Path):
    """Minutes each executed notebook in ``folder`` took: the sum of its cells' execution
    (the timestamps nbclient records in each cell's metadata)."""
    import nbformat
    import pandas as pd

    rows = {}
    for path in sorted(Path(folder).glob("*.ipynb")):
        seconds = 0.0
        for cell in nbformat.read(path, as_version=4).cells:
            timing = cell.get("metadata", {}).get("execution", {})
            start, end = timing.get("iopub.execute_input"), timing.get("shell.execute_reply")
            if start and end:
                seconds += (datetime.fromisoformat(end.replace("Z", "+00:00"))
                            - datetime.fromisoformat(start.replace("Z", "+00:00"))).total_seconds()
        rows[path.stem] = {"minutes": round(seconds / 60, 2)}
    return pd.DataFrame(rows).T.rename_axis("notebook")


class ReproduceError(RuntimeError):
    """A step of the reproduction failed; the message names the step."""


class Steps:
    """One line per step with its duration: what ``reproduce`` prints as it goes."""

    def __init__(self, total: int, t0: float | None = None):
        self.total, self.n = total, 0
        self.t0 = time.perf_counter() if t0 is None else t0  # the reproduction's start

    def __call__(self, title: str):
        self.n += 1
        print(f"[{self.n}/{self.total}] {title} ...", flush=True)
        return _Timer(title)

    def elapsed(self) -> float:
        return time.perf_counter() - self.t0


class _Timer:
    def __init__(self, title):
        self.title = title

    def __enter__(self):
        self.t = time.perf_counter()
        return self

    def __exit__(self, kind, exc, tb):
        if exc is None:
            print(f"      done in {time.perf_counter() - self.t:.0f} s", flush=True)


def _atomic_text(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def _save_fig(fig, path: Path) -> None:
    import matplotlib.pyplot as plt

    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.tmp.png")
    fig.savefig(tmp, dpi=120, bbox_inches="tight")
    os.replace(tmp, path)
    plt.close(fig)


def write_tables(cfg, out: Path, results: dict, table2: dict, icp: dict, mean_motion: dict,
                 validation: dict | None = None) -> dict:
    """Every table as Markdown + CSV, ours beside the paper's; returns name -> DataFrame.

    ``table2`` holds every DeepPCO seed (``"deeppco"``) and its two heads; Table I shows
    DeepPCO's first seed like every other model's single run, and the mean of its seeds.
    ``validation``: model -> [per seed {"val": metrics}], the validation tails' Table I.
    """
    from pco import paper
    from pco.ablations import mean_results
    from pco.tables import metrics_table, table_i, write_table

    label = lambda r: {paper.DISPLAY.get(k, k): v for k, v in r.items()}  # noqa: E731
    n_seeds = len(table2["deeppco"])
    seeds_label = f"DeepPCO, mean of {n_seeds} seeds"
    every = ("t_rel_m", "t_rmse_m", "r_rel_deg", "t_err_pct", "r_err_deg_per_100m", "r_err_deg_per_m",
             "n_segments")
    mean_deeppco = mean_results({"deeppco": table2["deeppco"]}, cfg.data.test, every)["deeppco"]
    tables = {
        "table_i": table_i({**label(results), seeds_label: mean_deeppco,
                            **label({"mean_motion": mean_motion})}),
        "table_i_paper": metrics_table(label(paper.TABLE_I)),
        "table_ii": metrics_table(label(mean_results(
            {m: table2[m] for m in ("translation_subnet", "flownet_subnet")}))),
        "table_ii_paper": metrics_table(label(paper.TABLE_II_MEAN)),
        "table_iii": metrics_table(label(mean_results(
            {"deeppco_single_branch": table2["deeppco_single_branch"],
             "deeppco": table2["deeppco"][:1]}))),
        "table_iii_paper": metrics_table(label(paper.TABLE_III)),
        "kitti_metric": metrics_table(
            {**label({"deeppco": results["deeppco"]}), seeds_label: mean_deeppco,
             **label({"kiss_icp": icp, "mean_motion": mean_motion})},
            ("t_err_pct", "r_err_deg_per_100m", "r_err_deg_per_m", "n_segments")),
        "kitti_metric_paper": metrics_table(label(paper.KITTI_04),
                                            ("t_err_pct", "r_err_deg_per_100m", "r_err_deg_per_m")),
    }
    if validation:
        tables["table_i_validation"] = validation_table(validation, seeds_label)
    tables["test_drive_halves"] = halves_table(cfg, results["deeppco"])
    tables["drives"] = drives_table(cfg)
    for seeds_model in ("translation_subnet", "flownet_subnet"):
        runs = {f"seed {s}": r for s, r in zip(cfg.train.seeds, table2[seeds_model])}
        tables[f"table_ii_runs_{seeds_model}"] = metrics_table(runs)
    for name, df in tables.items():
        write_table(df, out / "tables" / name)
    return tables


def validation_table(validation: dict, seeds_label: str):
    """Table I on the validation tails, each model against the mean-motion predictor.

    ``validation``: model -> [per seed {"val": metrics}]; DeepPCO gives its first seed and
    the mean of its seeds. The column ``t_rel vs mean motion (%)`` is what every choice of
    the profile is judged by (negative: below the mean-motion predictor).
    """
    import pandas as pd

    from pco import paper
    from pco.ablations import mean_results
    from pco.tables import TABLE_I

    floor = validation["mean_motion"][0]["val"]["t_rel_m"]
    rows = {}
    for model, per_seed in validation.items():
        if model == "deeppco":
            rows["DeepPCO"] = per_seed[0]["val"]
            rows[seeds_label] = mean_results({"m": per_seed}, metrics=TABLE_I)["m"]["val"]
        else:
            label = paper.DISPLAY.get(model, model)
            rows[label if len(per_seed) == 1 else f"{label}, mean of {len(per_seed)} seeds"] = (
                mean_results({"m": per_seed}, metrics=TABLE_I)["m"]["val"])
    df = pd.DataFrame({name: {"val: t_rel (m)": r["t_rel_m"],
                              "val: t RMSE Euclidean (m)": r["t_rmse_m"],
                              "val: r_rel (deg)": r["r_rel_deg"],
                              "t_rel vs mean motion (%)": 100.0 * (r["t_rel_m"] / floor - 1.0)}
                       for name, r in rows.items()}).T
    df.index.name = "model"
    return df


def _coverage(cfg, sequence: str):
    """Per scan, the fraction of panorama pixels that hold a return (the encoded cache)."""
    import numpy as np

    from pco.dataset import open_cache

    return (np.asarray(open_cache(cfg, sequence, "panoramic")[0]) > 0).mean(axis=(1, 2))


def halves_table(cfg, result: dict):
    """DeepPCO (first seed) on each half of each test drive: t_rel, the bias of its forward
    motion and the true forward motion (m per frame), and the panorama coverage there."""
    import numpy as np
    import pandas as pd

    from pco.experiments import relative_targets
    from pco.geometry import relative_poses, to_6dof

    rows = {}
    for seq in cfg.data.test:
        truth = relative_targets(cfg, seq)
        pred = to_6dof(relative_poses(result[seq]["poses"]))
        filled = _coverage(cfg, seq)
        n = len(truth) // 2
        for half, part in (("first half", slice(0, n)), ("second half", slice(n, None))):
            err = pred[part, :3] - truth[part, :3]
            rows[f"{seq}: {half}"] = {
                "t_rel (m)": float(np.sqrt(np.mean(err ** 2))),
                "forward bias (m)": float(err[:, 0].mean()),
                "forward motion (m/frame)": float(truth[part, 0].mean()),
                "pixels with a return (%)": 100.0 * float(filled[part].mean())}
    df = pd.DataFrame(rows).T
    df.index.name = "DeepPCO on"
    return df


def drives_table(cfg):
    """Every drive's forward motion (m per frame) and panorama coverage: what the test drives
    share with the training drives and what they do not."""
    import pandas as pd

    from pco.experiments import relative_targets

    rows = {}
    for seq in cfg.data.sequences:
        motion = relative_targets(cfg, seq)[:, 0]
        filled = _coverage(cfg, seq)
        rows[seq] = {"split": "test" if seq in cfg.data.test else "train",
                     "forward motion (m/frame)": float(motion.mean()),
                     "min pixels with a return (%)": 100.0 * float(filled.min()),
                     "mean pixels with a return (%)": 100.0 * float(filled.mean())}
    df = pd.DataFrame(rows).T
    df.index.name = "sequence"
    return df


def write_figures(cfg, out: Path, results: dict, icp: dict) -> list[Path]:
    """Trajectories (DeepPCO, Two-stream, KISS-ICP, ground truth), per-frame errors, drift."""
    from pco import viz
    from pco.data.kitti import KittiOdometry
    from pco.evaluate import kitti_segment_errors
    from pco.geometry import relative_poses, to_6dof

    paths = []
    for seq in cfg.data.test:
        gt = KittiOdometry(cfg.data_root, seq).poses
        trajectories = {"ground truth": gt, "DeepPCO": results["deeppco"][seq]["poses"],
                        "Two-stream": results["two_stream"][seq]["poses"],
                        "KISS-ICP": icp[seq]["poses"]}
        fig = viz.plot_trajectories(trajectories, title=f"sequence {seq}")
        paths.append(out / "figures" / f"trajectory_{seq}.png")
        _save_fig(fig, paths[-1])
        preds = {m: to_6dof(relative_poses(results[m][seq]["poses"])) for m in ("deeppco", "two_stream")}
        fig = viz.plot_per_frame_errors(to_6dof(relative_poses(gt)), preds,
                                        title=f"per-frame error, sequence {seq}")
        paths.append(out / "figures" / f"per_frame_error_{seq}.png")
        _save_fig(fig, paths[-1])
        curves = {name: kitti_segment_errors(gt, poses, cfg.eval.segment_lengths)
                  for name, poses in (("DeepPCO", results["deeppco"][seq]["poses"]),
                                      ("KISS-ICP", icp[seq]["poses"]))}
        if all(len(c["length_m"]) for c in curves.values()):
            fig = viz.plot_error_vs_length(curves, title=f"drift vs segment length, sequence {seq}")
            paths.append(out / "figures" / f"error_vs_length_{seq}.png")
            _save_fig(fig, paths[-1])
    return paths


def write_beyond(cfg, out: Path, prior_rows: list[dict], trajectories: dict,
                 robustness_rows: list[dict]) -> dict:
    """Notebooks 07 and 08 in the report: their tables (Markdown + CSV), their figures in
    ``figures/beyond/`` and the findings in a sentence each; returns what ``write_report``
    shows."""
    import pandas as pd

    from pco import viz
    from pco.learned_prior import failing_skip, failures_by_skip, ordinal
    from pco.robustness import breaking_level

    tables = {"prior": pd.DataFrame(prior_rows).round(4),
              # the networks' speed is not what this study measures: no fps column
              "robustness": pd.DataFrame(robustness_rows).drop(columns=["unit", "fps"],
                                                               errors="ignore").round(4)}
    for name, df in tables.items():
        (out / "tables").mkdir(parents=True, exist_ok=True)
        _atomic_text(out / "tables" / f"{name}.csv", df.to_csv(index=False))
        _atomic_text(out / "tables" / f"{name}.md", df.to_markdown(index=False, floatfmt=".4f"))
    figures = out / "figures" / "beyond"
    findings = []
    for seq in cfg.prior.sequences:
        counts = {m: failures_by_skip(prior_rows, seq, m)
                  for m in ("kiss-icp", "kiss-icp + deeppco")}
        start = {m: failing_skip(prior_rows, seq, m) for m in counts}
        said = {m: ", ".join(str(n) for n in counts[m].values())
                + (f" (more than with every scan from every {ordinal(start[m])} scan on)"
                   if start[m] else " (never more than with every scan)") for m in counts}
        findings.append(f"Learned prior (07), drive {seq} with every k-th scan kept, k = "
                        f"{', '.join(str(k) for k in counts['kiss-icp'])}: registration failures "
                        f"of KISS-ICP with its constant-velocity guess {said['kiss-icp']}; "
                        f"started from DeepPCO's pose {said['kiss-icp + deeppco']}.")
        _save_fig(viz.plot_error_vs_skip(prior_rows, seq), figures / f"error_vs_skip_{seq}.png")
    names = [d for d in trajectories if not d.endswith("every scan")]
    _save_fig(viz.plot_prior_trajectories(trajectories, names[-4:]),
              figures / "prior_trajectories.png")
    first = []
    for kind in dict.fromkeys(r["kind"] for r in robustness_rows):
        broke = {m: lv for m, lv in breaking_level(robustness_rows, kind).items() if lv is not None}
        unit = next(r["unit"] for r in robustness_rows if r["kind"] == kind)
        if broke:  # the method whose t_rel doubles at the mildest level
            order = sorted({r["level"] for r in robustness_rows if r["kind"] == kind},
                           key=lambda v: -v if kind in ("beams", "fog") else v)
            m = min(broke, key=lambda m: order.index(broke[m]))
            first.append(f"{kind}: {m} first ({broke[m]:g} {unit})")
        else:
            first.append(f"{kind}: none at the levels studied")
        _save_fig(viz.plot_corruption_curves(robustness_rows, kind),
                  figures / f"corruption_{kind}.png")
    findings.append("Robustness (08), the method whose t_rel doubles from its clean value at the "
                    "mildest level: " + "; ".join(first) + ".")
    _atomic_text(out / "tables" / "findings.md", "\n".join(f"- {f}" for f in findings) + "\n")
    return {"tables": tables, "findings": findings,
            "figures": sorted(figures.glob("*.png"))}


def recipes_markdown(cfg) -> str:
    """One line per trained model: its epochs, augmentations and what its recipe changes."""
    from pco import experiments as ex
    from pco.config import for_model

    lines = []
    for model in dict.fromkeys((*ex.TABLE_I_MODELS, *ex.TABLE_III_MODELS)):
        t = for_model(cfg, model).train
        extras = [name for name, on in (("reverse", t.reverse_aug), ("mirror", t.mirror_aug))
                  if on]
        recipe = cfg.recipes.get(model)
        lines.append(f"- `{model}`: {t.epochs} epochs, batch {t.batch_size}, lr {t.lr:g} "
                     f"halved every {t.lr_step}, augmentation: {', '.join(extras) or 'none'}"
                     + (f"; its own recipe: {recipe}" if recipe else ""))
    return "\n".join(lines)


def write_report(cfg, out: Path, tables: dict, minutes: float, device: str,
                 beyond: dict | None = None) -> Path:
    """REPORT.md: our tables beside the paper's, with what the run was; then notebooks 07
    and 08 (``write_beyond``)."""
    data = "real KITTI" if cfg.uses_real_kitti else "synthetic KITTI (simulated HDL-64E)"
    md = lambda df: df.to_markdown(floatfmt=".4f")  # noqa: E731
    parts = [
        "# DeepPCO reproduction report", "",
        f"Profile `{cfg.name}` on {data} at `{_relative(cfg.data_root)}`; device {device}; "
        f"{cfg.encoding.height}x{cfg.encoding.width} panoramic images; networks at width "
        f"{cfg.model.width:g}; {cfg.train.epochs} epochs; seeds {cfg.train.seeds}; "
        f"total {minutes:.1f} min. Generated {datetime.now():%Y-%m-%d %H:%M}.",
        "", "Orientation errors in deg (see `pco/paper.py` for how the paper's unit is read). "
        "t_rel is the RMSE over the frames and the three axes (the Euclidean RMSE / sqrt(3)), "
        "r_rel the same over the three Euler angles; beside t_rel, the Euclidean translation "
        "RMSE (m) of each step, which the paper does not report.", "",
        "## What each model was trained with", "", recipes_markdown(cfg), "",
    ]
    if "table_i_validation" in tables:
        parts += [
            "## Table I on the validation tails (what every choice was made on)", "",
            f"The last {cfg.train.val_fraction:.0%} of each training drive, held out from "
            "training; the mean-motion predictor outputs the mean relative pose of the "
            "training pairs. The test drives below were never used to decide anything.", "",
            md(tables["table_i_validation"]), ""]
    parts += [
        "## Table I: per-frame relative pose RMSE on the test sequences", "",
        "Ours (the mean-motion predictor always outputs the training pairs' mean relative pose):",
        "", md(tables["table_i"]), "", "The paper's:", "", md(tables["table_i_paper"]), "",
        "### How the test drives differ from the training drives", "",
        "DeepPCO (first seed) on each half of each test drive: its translation error, the mean "
        "error of its forward motion (negative: it says the car moved less than it did), the "
        "true forward motion and the share of panorama pixels holding a return:", "",
        md(tables["test_drive_halves"]), "",
        "Every drive's forward motion and coverage (a drive faster or emptier than the training "
        "drives is one the networks never saw):", "", md(tables["drives"]),
        "", "## KITTI devkit metric: DeepPCO vs a conventional LiDAR odometry", "",
        f"Segments of {cfg.eval.segment_lengths} m. Ours (KISS-ICP in place of LOAM):", "",
        md(tables["kitti_metric"]), "", "The paper's (sequence 04):", "",
        md(tables["kitti_metric_paper"]),
        "", f"## Table II: each sub-network alone (mean of {len(cfg.train.seeds)} seeds)", "",
        "Each DeepPCO run holds both sub-networks trained exactly as if alone (no shared weight,",
        "the loss a sum over them): each row reads one sub-network's full 6-DoF output.", "",
        md(tables["table_ii"]), "", "The paper's (mean of 5 runs):", "", md(tables["table_ii_paper"]),
        "", "Per seed, Translation sub-network only:", "",
        md(tables["table_ii_runs_translation_subnet"]), "",
        "Per seed, FlowNet orientation sub-network only:", "",
        md(tables["table_ii_runs_flownet_subnet"]),
        "", f"## Table III: single-branch vs two-branch heads (seed {cfg.train.seed})", "",
        md(tables["table_iii"]), "",
        "The paper's:", "", md(tables["table_iii_paper"]), "",
        "## Figures", "", *[f"![{p.stem}](figures/{p.name})" for p in sorted((out / "figures").glob("*.png"))],
    ]
    if beyond:
        md_plain = lambda df: df.to_markdown(index=False, floatfmt=".4f")  # noqa: E731
        parts += [
            "", "## Beyond the paper (notebooks 07 and 08)", "",
            *[f"- {line}" for line in beyond["findings"]], "",
            "### DeepPCO's pose as KISS-ICP's initial guess", "",
            "Three odometries on the same scans: DeepPCO alone, KISS-ICP with its "
            "constant-velocity guess, KISS-ICP starting from DeepPCO's relative pose. "
            f"Failures: frames whose relative pose errs more than {cfg.prior.max_t_m} m or "
            f"{cfg.prior.max_r_deg} deg; fps: frames per second here (DeepPCO on encoded "
            "scans; the guided KISS-ICP includes DeepPCO's pass).", "",
            md_plain(beyond["tables"]["prior"]), "",
            "### Corruption curves", "",
            "Each corruption at each level on the test drives: DeepPCO trained on clean scans, "
            "DeepPCO trained with the corruptions as augmentation (`deeppco_augmented`), "
            "KISS-ICP; the clean drive is each curve's first level.", "",
            md_plain(beyond["tables"]["robustness"]), "",
            *[f"![{p.stem}](figures/beyond/{p.name})" for p in beyond["figures"]]]
    parts += ["", "Executed notebooks (with HTML) are in `notebooks/`; every table as Markdown "
              "and CSV in `tables/`."]
    path = out / "REPORT.md"
    _atomic_text(path, "\n".join(parts) + "\n")
    return path


README = PROJECT_ROOT / "README.md"
README_BLOCK = ("<!-- results: written by `python -m pco reproduce --publish` -->",
                "<!-- results: end -->")


def readme_results(folder: Path) -> str:
    """The README's results block: the published report's Table I, test and validation."""
    tables = Path(folder) / "tables"
    parts = [README_BLOCK[0], "",
             f"From [`{_relative(Path(folder) / 'REPORT.md')}`]"
             f"({_relative(Path(folder) / 'REPORT.md')}), the last quick reproduction. "
             "Validation tails (what every choice was made on):", "",
             (tables / "table_i_validation.md").read_text().strip(), "",
             "Test drives (reported as they came, never used to decide):", "",
             (tables / "table_i.md").read_text().strip(), ""]
    if (tables / "notebook_times.md").is_file():
        parts += ["Each notebook's time in this run (on a 2-core CPU, the trainings already done "
                  "by the reproduction; on tiny each takes seconds to a minute):", "",
                  (tables / "notebook_times.md").read_text().strip(), ""]
    if (tables / "findings.md").is_file():  # notebooks 07 and 08
        parts += ["Beyond the paper:", "", (tables / "findings.md").read_text().strip(), ""]
    parts += [README_BLOCK[1]]
    return "\n".join(parts)


def publish(out: Path, folder: Path, readme: Path = README) -> Path:
    """Copy a results folder's report, tables, figures, executed notebooks and config into
    ``folder`` (no weights, no HTML) and rewrite the README's results block from it."""
    import shutil

    folder = Path(folder)
    tmp = folder.with_name(f".{folder.name}.tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    for name in ("REPORT.md", "config.yaml"):
        shutil.copy2(out / name, tmp / name)
    for sub in ("tables", "figures"):
        shutil.copytree(out / sub, tmp / sub)
    if (out / "notebooks").is_dir():  # the executed course, readable on the repository's page
        (tmp / "notebooks").mkdir()
        for nb in sorted((out / "notebooks").glob("*.ipynb")):
            shutil.copy2(nb, tmp / "notebooks" / nb.name)
    shutil.rmtree(folder, ignore_errors=True)
    os.replace(tmp, folder)
    text = readme.read_text()
    start, end = text.find(README_BLOCK[0]), text.find(README_BLOCK[1])
    if start < 0 or end < start:
        raise PublishError(f"{readme}: no results block ({README_BLOCK[0]} ... "
                            f"{README_BLOCK[1]}) to rewrite")
    _atomic_text(readme, text[:start] + readme_results(folder) + text[end + len(README_BLOCK[1]):])
    return folder


def _link_latest(out: Path) -> None:
    link = out.parent / "latest"
    tmp = out.parent / f".latest.tmp{os.getpid()}"
    tmp.unlink(missing_ok=True)
    tmp.symlink_to(out.name)
    os.replace(tmp, link)


def reproduce(profile: str | None = None, kitti_root: str | None = None, fresh: bool = False,
              notebooks: bool = True, results_dir: Path | None = None, dry_run: bool = False,
              yes: bool = False, publish_to: Path | None = None) -> Path | None:
    """Data -> caches -> every training -> evaluation -> tables, figures, notebooks, REPORT.md.

    First the plan (``pco.plan``): trainings, time, disk and device, before anything is
    written; not enough disk stops here. ``dry_run`` stops after it; on a terminal a run
    over an hour or 5 GB asks first unless ``yes``.
    """
    import shutil

    import torch
    import yaml

    from pco import experiments as ex
    from pco.config import load_config
    from pco.data import ensure_dataset
    from pco.dataset import build_cache
    from pco.models import ENCODING
    from pco.plan import PlanError, make_plan

    if kitti_root:
        os.environ["PCO_KITTI_ROOT"] = kitti_root
    cfg = load_config(profile)
    device = torch.device("cuda" if torch.cuda.is_available() else "cpu")
    from pco.train import mixed_precision, precision_name

    amp = mixed_precision(device) if cfg.train.amp else None
    device_name = (torch.cuda.get_device_name(0) if device.type == "cuda"
                   else f"CPU, {torch.get_num_threads()} threads")
    device_name += (", training in float32" if amp is None else
                    f", training in {precision_name(amp)} where it is exact enough"
                    " (pco.train.mixed_precision)")
    started = time.perf_counter()
    plan = make_plan(cfg, device, device_name, fresh=fresh)
    print(plan.first_screen(), flush=True)
    plan.check_disk()
    if dry_run:
        print("\n--dry-run: nothing trained, nothing written", flush=True)
        return None
    if plan.needs_asking() and not yes:
        if sys.stdin is not None and sys.stdin.isatty():
            answer = input(f"\nthis run takes about {plan.seconds / 3600:.1f} h and writes "
                           f"{plan.bytes / 2**30:.1f} GB; go on? [y/N] ")
            if answer.strip().lower() not in ("y", "yes"):
                raise PlanError("stopped before writing anything (answered no)")
        else:
            print("\nno terminal to ask: going on (--yes says so without this line)", flush=True)
    results_root = Path(results_dir) if results_dir else cfg.results_dir
    out = results_root / datetime.now().strftime("%Y%m%d-%H%M%S")
    runs = [(t.model, t.seed) for t in plan.trainings]
    step = Steps(7 + (1 if notebooks else 0), started)
    print(f"\n{len(runs)} trainings, results in {_relative(out)}", flush=True)
    if fresh:
        for folder in (cfg.runs_dir, cfg.cache_dir):
            shutil.rmtree(folder, ignore_errors=True)

    with step(f"data: {'real' if cfg.uses_real_kitti else 'synthetic'} KITTI at {cfg.data_root}"):
        ensure_dataset(cfg, progress=True)
    with step("encoded caches (panoramic, pointnet, pointgrid)"):
        for encoding in sorted(set(ENCODING.values())):
            build_cache(cfg, encoding, cfg.data.sequences, progress=True)
    with step(f"training {len(runs)} runs"):
        run_dirs = {}
        for i, (model, seed) in enumerate(runs, 1):
            print(f"      ({i}/{len(runs)}) {model}, seed {seed}", flush=True)
            scfg = copy.deepcopy(cfg)
            scfg.train.seed = seed
            run_dirs[model, seed] = ex.trained_run(scfg, model, verbose=False)
    with step("evaluation: validation tails and test drives, KISS-ICP, mean-motion predictor"):
        evaluated, validated = {}, {}
        wanted = [(m, s) for m, s in runs if m != "deeppco" or s == cfg.train.seed]
        wanted += [(m, s) for s in cfg.train.seeds for m in (*ex.TABLE_II_MODELS, "deeppco")]
        for model, seed in dict.fromkeys(wanted):  # Table II: heads of the DeepPCO runs
            scfg = copy.deepcopy(cfg)
            scfg.train.seed = seed
            run = run_dirs[ex.training_model(model), seed]
            evaluated[model, seed] = ex.evaluate_run(scfg, model, run)
            if cfg.train.val_fraction > 0:
                validated[model, seed] = {ex.VALIDATION: ex.evaluate_validation(scfg, model, run)}
        results = {m: evaluated[m, cfg.train.seed] for m in ex.TABLE_I_MODELS}
        table2 = {m: [evaluated[m, s] for s in cfg.train.seeds]
                  for m in (*ex.TABLE_II_MODELS, "deeppco")}
        table2["deeppco_single_branch"] = [evaluated["deeppco_single_branch", cfg.train.seed]]
        icp = ex.icp_results(cfg, progress=True)
        mean_motion = ex.mean_motion_results(cfg)
        validation = None
        if validated:
            validation = {m: [validated[m, s] for s in
                              (cfg.train.seeds if m == "deeppco" else [cfg.train.seed])]
                          for m in (*ex.TABLE_I_MODELS, "deeppco_single_branch")}
            validation.update({m: [validated[m, s] for s in cfg.train.seeds]
                               for m in ex.TABLE_II_MODELS})
            validation["mean_motion"] = [{ex.VALIDATION: ex.mean_motion_validation(cfg)}]
    with step("beyond the paper: DeepPCO as KISS-ICP's guess (07), corruption curves (08)"):
        from pco import learned_prior, robustness

        deeppco_run = run_dirs["deeppco", cfg.train.seed]
        prior_rows, trajectories = learned_prior.study(cfg, deeppco_run, progress=True)
        robustness_rows = robustness.study(cfg, {
            "deeppco": deeppco_run,
            "deeppco augmented": run_dirs["deeppco_augmented", cfg.train.seed]}, progress=True)
    with step("tables and figures"):
        tables = write_tables(cfg, out, results, table2, icp, mean_motion, validation)
        beyond = write_beyond(cfg, out, prior_rows, trajectories, robustness_rows)
        figures = write_figures(cfg, out, results, icp)
        _atomic_text(out / "config.yaml", yaml.safe_dump(cfg.to_dict(), sort_keys=False))
        print(f"      {len(tables)} tables, {len(figures)} figures", flush=True)
    if notebooks:
        with step("notebooks 01-08, executed headless"):
            for nb in course_notebooks(1, 8):
                print(f"      {nb.name}", flush=True)
                execute_notebook(nb, out / "notebooks", cfg.name,
                                 env={"PCO_KITTI_ROOT": kitti_root} if kitti_root else None)
            times = notebook_times(out / "notebooks")
            _atomic_text(out / "tables" / "notebook_times.md", times.to_markdown())
            _atomic_text(out / "tables" / "notebook_times.csv", times.to_csv())
    with step("REPORT.md"):
        report = write_report(cfg, out, tables, step.elapsed() / 60, device_name, beyond)
        _link_latest(out)
    print(f"\nresults: {out} (also {results_root / 'latest'})\nreport:  {report}", flush=True)
    if publish_to:
        print(f"published: {publish(out, Path(publish_to))} and the README's results block",
              flush=True)
    for name in ("table_i",):
        print(f"\n{tables[name].to_markdown(floatfmt='.4f')}")
    return out
