"""``reproduce``: the reproduction as the list of its named steps, each printed as one line.

Each step below is one function; the writers of what they produce (tables, figures, the
section beyond the paper, REPORT.md, the executed notebooks, publishing) are the other
modules of ``pco.report``.
"""

from __future__ import annotations

import copy
import os
import shutil
import sys
import time
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path

from pco.config.profile import relative_path
from pco.report.beyond import write_beyond
from pco.report.document import write_report
from pco.report.figures import write_figures
from pco.report.files import atomic_text, link_latest
from pco.report.notebooks import run_notebooks
from pco.report.publishing import publish
from pco.report.tables import write_tables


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


def reproduce(profile: str | None = None, kitti_root: str | None = None, fresh: bool = False,
              notebooks: bool = True, results_dir: Path | None = None, dry_run: bool = False,
              yes: bool = False, publish_to: Path | None = None) -> Path | None:
    """Data -> caches -> every training -> evaluation -> tables, figures, notebooks, REPORT.md.

    First the plan (``pco.report.plan``): trainings, time, disk and device, before anything is
    written; not enough disk stops here. ``dry_run`` stops after it; on a terminal a run
    over an hour or 5 GB asks first unless ``yes``.
    """
    from pco.config.profile import load_config
    from pco.data import check_root, ensure_dataset
    from pco.report.plan import make_plan

    if kitti_root:
        os.environ["PCO_KITTI_ROOT"] = kitti_root
    cfg = load_config(profile)
    check_root(cfg)  # real KITTI: its folder, before the plan counts its scans
    device, device_name = training_device(cfg)
    started = time.perf_counter()
    plan = make_plan(cfg, device, device_name, fresh=fresh)
    if not go_ahead(plan, dry_run, yes):
        return None
    results_root = Path(results_dir) if results_dir else cfg.results_dir
    out = results_root / datetime.now().strftime("%Y%m%d-%H%M%S")
    runs = [(t.model, t.seed) for t in plan.trainings]
    step = Steps(7 + (1 if notebooks else 0), started)
    print(f"\n{len(runs)} trainings, results in {relative_path(out)}", flush=True)
    if fresh:
        for folder in (cfg.runs_dir, cfg.cache_dir):
            shutil.rmtree(folder, ignore_errors=True)

    with step(f"data: {'real' if cfg.uses_real_kitti else 'synthetic'} KITTI at {cfg.data_root}"):
        ensure_dataset(cfg, progress=True)
    with step("encoded caches (panoramic, pointnet, pointgrid; corrupted training drives)"):
        build_caches(cfg, [model for model, _ in runs])
    with step(f"training {len(runs)} runs"):
        run_dirs = train_all(cfg, runs)
    with step("evaluation: validation and test drives, KISS-ICP, mean-motion predictor"):
        scores = evaluate_all(cfg, runs, run_dirs)
    with step("beyond the paper: DeepPCO as KISS-ICP's guess (07), corruption curves (08)"):
        studies = run_studies(cfg, run_dirs)
    with step("tables and figures"):
        tables, beyond = write_tables_and_figures(cfg, out, scores, studies)
    if notebooks:
        with step("notebooks 01-08, executed headless"):
            run_notebooks(out, cfg.name, kitti_root)
    with step("REPORT.md"):
        reused = sum(t.status == "reuse" for t in plan.trainings), len(plan.trainings)
        report = write_report(cfg, out, tables, step.elapsed() / 60, device_name, beyond,
                              flownet_starts(cfg, run_dirs), reused)
        link_latest(out)
        keep_caches_only(cfg)
    print(f"\nresults: {out} (also {results_root / 'latest'})\nreport:  {report}", flush=True)
    if publish_to:
        print(f"published: {publish(out, Path(publish_to))} and the README's results block",
              flush=True)
    for name in ("table_i",):
        print(f"\n{tables[name].to_markdown(floatfmt='.4f')}")
    return out


def training_device(cfg):
    """(torch device the trainings use, its description with the precision they train in)."""
    import torch

    from pco.training.train import mixed_precision, precision_name

    device = torch.device("cuda" if torch.cuda.is_available() else "cpu")
    amp = mixed_precision(device) if cfg.train.amp else None
    device_name = (torch.cuda.get_device_name(0) if device.type == "cuda"
                   else f"CPU, {torch.get_num_threads()} threads")
    device_name += (", training in float32" if amp is None else
                    f", training in {precision_name(amp)} where it is exact enough"
                    " (pco.training.train.mixed_precision)")
    return device, device_name


def go_ahead(plan, dry_run: bool, yes: bool) -> bool:
    """The plan's first screen; PlanError when the disk is short or the user says no; False
    for ``dry_run``. On a terminal a long or large run asks first unless ``yes``."""
    from pco.report.plan import PlanError

    print(plan.first_screen(), flush=True)
    plan.check_disk()
    if dry_run:
        print("\n--dry-run: nothing trained, nothing written", flush=True)
        return False
    if plan.needs_asking() and not yes:
        if sys.stdin is not None and sys.stdin.isatty():
            answer = input(f"\n{'; '.join(plan.questions())}; go on? [y/N] ")
            if answer.strip().lower() not in ("y", "yes"):
                raise PlanError("stopped before writing anything (answered no)")
        else:
            print("\nno terminal to ask: going on (--yes says so without this line)", flush=True)
    return True


def build_caches(cfg, models=()) -> None:
    """Every encoding a model reads, of every sequence, and the corrupted training drives that
    a model of ``models`` mixes in (``train.corruption_aug``), reused where already cached:
    the caches the first screen counts in this step (``plan.missing_caches``)."""
    from pco.models import ENCODING
    from pco.training.dataset import build_cache
    from pco.training.training_data import corrupted_training_caches

    for encoding in sorted(set(ENCODING.values())):
        build_cache(cfg, encoding, cfg.drives, progress=True)
    for encoding, sequence, corruption in corrupted_training_caches(cfg, models):
        build_cache(cfg, encoding, [sequence], progress=True, corruption=corruption)


def keep_caches_only(cfg) -> None:
    """Under ``data.cache_only``, once everything is written: the scans of the drives that
    only their caches are read from removed (``pco.data.pruned``)."""
    from pco.data import cache_only_drives, prune_scans

    if (pruned := cache_only_drives(cfg)) and (freed := prune_scans(cfg, pruned)):
        print(f"      data.cache_only: the scans of {', '.join(pruned)} removed, their caches "
              f"kept ({freed / 2**30:.1f} GB)", flush=True)


def _seeded(cfg, seed: int):
    scfg = copy.deepcopy(cfg)
    scfg.train.seed = seed
    return scfg


def train_all(cfg, runs: list[tuple[str, int]]) -> dict[tuple[str, int], Path]:
    """(model, seed) -> its run folder: each planned training reused, resumed or trained."""
    from pco.evaluation import experiments as ex

    run_dirs = {}
    for i, (model, seed) in enumerate(runs, 1):
        print(f"      ({i}/{len(runs)}) {model}, seed {seed}", flush=True)
        run_dirs[model, seed] = ex.trained_run(_seeded(cfg, seed), model, verbose=False)
    return run_dirs


@dataclass
class Scores:
    """What the tables are written from: each model's metrics per test drive, and more."""

    results: dict  # Table I's models at ``train.seed``: model -> sequence -> metrics
    table2: dict  # Tables II and III: model -> [per seed, sequence -> metrics]
    icp: dict  # KISS-ICP: sequence -> metrics
    mean_motion: dict  # the mean-motion predictor: sequence -> metrics
    # model -> [per seed {"val": metrics, "held_out": means}] on the validation set
    validation: dict | None


def evaluate_all(cfg, runs: list[tuple[str, int]], run_dirs: dict) -> Scores:
    """Every run on the test drives (and its validation tails), Table II's heads of the
    DeepPCO runs, KISS-ICP and the mean-motion predictor."""
    from pco.evaluation import experiments as ex
    from pco.studies.held_out import HELD_OUT, UNSEEN, evaluate_held_out, mean_motion_scores

    evaluated, validated = {}, {}
    per_seed = (*ex.TABLE_II_MODELS, "deeppco", "deeppco_single_branch")
    wanted = [(m, s) for m, s in runs if m not in per_seed or s == cfg.train.seed]
    wanted += [(m, s) for s in cfg.train.seeds for m in per_seed]
    for model, seed in dict.fromkeys(wanted):  # Table II: alone, or heads of the DeepPCO runs
        scfg = _seeded(cfg, seed)
        run = run_dirs[ex.training_model(model, cfg), seed]
        evaluated[model, seed] = ex.evaluate_run(scfg, model, run)
        if cfg.validates:
            validated[model, seed] = {ex.VALIDATION: ex.evaluate_validation(scfg, model, run)}
        if cfg.held_out:  # data.val and the further drives, each whole
            validated[model, seed][HELD_OUT] = evaluate_held_out(scfg, model, run)
        if cfg.unseen:  # the drives of styles no training drive has
            validated[model, seed][UNSEEN] = evaluate_held_out(scfg, model, run, UNSEEN)
    results = {m: evaluated[m, cfg.train.seed] for m in ex.TABLE_I_MODELS}
    table2 = {m: [evaluated[m, s] for s in cfg.train.seeds] for m in per_seed}
    icp = ex.icp_results(cfg, progress=True)
    mean_motion = ex.mean_motion_results(cfg)
    validation = None
    if validated:
        validation = {m: [validated[m, s] for s in
                          (cfg.train.seeds if m in per_seed else [cfg.train.seed])]
                      for m in (*ex.TABLE_I_MODELS, "deeppco_single_branch")}
        validation.update({m: [validated[m, s] for s in cfg.train.seeds]
                           for m in ex.TABLE_II_MODELS})
        validation["mean_motion"] = [{ex.VALIDATION: ex.mean_motion_validation(cfg)}]
        if cfg.held_out:
            validation["mean_motion"][0][HELD_OUT] = mean_motion_scores(cfg)
        if cfg.unseen:
            validation["mean_motion"][0][UNSEEN] = mean_motion_scores(cfg, cfg.unseen)
    return Scores(results, table2, icp, mean_motion, validation)


def flownet_starts(cfg, run_dirs: dict) -> dict[str, list[str]]:
    """What FlowNetS started from -> the trainings ("model seed") that started from it, as
    each run recorded it (``run.json``; a run from before it did: from its config)."""
    import json

    from pco.models import flownet_start

    starts: dict[str, list[str]] = {}
    for (model, seed), run in run_dirs.items():
        meta = json.loads((Path(run) / "run.json").read_text())
        line = meta.get("flownet", flownet_start(model, cfg.train.flownet_weights))
        if line is not None:
            starts.setdefault(line, []).append(f"{model} {seed}")
    return starts


def run_studies(cfg, run_dirs: dict) -> tuple[list[dict], dict, list[dict]]:
    """Notebooks 07 and 08 on the reproduction's DeepPCO runs: (the learned prior's rows, its
    trajectories, the robustness rows)."""
    from pco.studies import learned_prior, robustness

    deeppco_run = run_dirs["deeppco", cfg.train.seed]
    prior_rows, trajectories = learned_prior.study(cfg, deeppco_run, progress=True)
    robustness_rows = robustness.study(cfg, {
        "deeppco": deeppco_run,
        "deeppco augmented": run_dirs["deeppco_augmented", cfg.train.seed]}, progress=True)
    return prior_rows, trajectories, robustness_rows


def write_tables_and_figures(cfg, out: Path, scores: Scores, studies: tuple
                             ) -> tuple[dict, dict]:
    """Every table and figure, the beyond section's too, and the resolved ``config.yaml``;
    returns (name -> table, what ``write_report`` shows of the studies)."""
    import yaml

    tables = write_tables(cfg, out, scores.results, scores.table2, scores.icp,
                          scores.mean_motion, scores.validation)
    beyond = write_beyond(cfg, out, *studies)
    figures = write_figures(cfg, out, scores.results, scores.icp)
    atomic_text(out / "config.yaml", yaml.safe_dump(cfg.to_dict(), sort_keys=False))
    print(f"      {len(tables)} tables, {len(figures)} figures", flush=True)
    return tables, beyond
