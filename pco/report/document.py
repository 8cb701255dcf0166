"""REPORT.md: our tables beside the paper's, what each model was trained with, the figures
and the section beyond the paper."""

from __future__ import annotations

from datetime import datetime
from pathlib import Path

from pco.config.profile import relative_path
from pco.report.files import atomic_text
from pco.studies import held_out
from pco.studies.verdicts import bullet_block, summary


def recipes_markdown(cfg) -> str:
    """One line per trained model: its epochs, augmentations and what its recipe changes."""
    from pco.config.profile import for_model
    from pco.evaluation import experiments as ex

    lines = []
    for model in dict.fromkeys((*ex.TABLE_I_MODELS, *ex.TABLE_III_MODELS)):
        t = for_model(cfg, model).train
        extras = [name for name, on in (("reverse", t.reverse_aug), ("mirror", t.mirror_aug),
                                        (f"yaw up to {t.yaw_aug:g} deg", t.yaw_aug),
                                        (f"world scaled by up to exp(+-{t.scale_aug:g})",
                                         t.scale_aug)) if on]
        schedule = ("to zero on a cosine" if t.lr_schedule == "cosine"
                    else f"halved every {t.lr_step}")
        pairs = f", pairs (i, i + k) for k in {t.skips}" if t.skips != [1] else ""
        recipe = cfg.recipes.get(model)
        lines.append(f"- `{model}`: {t.epochs} epochs, batch {t.batch_size}, lr {t.lr:g} "
                     f"{schedule}{pairs}, augmentation: {', '.join(extras) or 'none'}"
                     + (f"; its own recipe: {recipe}" if recipe else ""))
    return "\n".join(lines)


def epochs_line(cfg) -> str:
    """'8 epochs', or with per-model recipes 'DeepPCO 6 epochs, the others 8' (each model's in
    the recipes' lines)."""
    from pco.config.profile import for_model
    from pco.evaluation import experiments as ex

    own = for_model(cfg, "deeppco").train.epochs
    others = {for_model(cfg, m).train.epochs for m in ex.TABLE_I_MODELS if m != "deeppco"}
    if others == {own}:
        return f"{own} epochs"
    return f"DeepPCO {own} epochs, the others {'/'.join(map(str, sorted(others)))}"


def flownet_markdown(starts: dict[str, list[str]] | None) -> list[str]:
    """One line per start of FlowNetS (pretrained from FILE, or from scratch) with the
    trainings that took it."""
    return [f"- {line}: {', '.join(names)}" for line, names in (starts or {}).items()]


def recipe_check_line(cfg) -> list[str]:
    """Where this run trains Section V-B's recipe: what the committed recipe check found
    for it at small size (``pco.studies.recipe_check``), collapsed models named."""
    from pco.studies.recipe_check import REPORT_DIR, read_collapsed, trains_paper_recipe

    if not trains_paper_recipe(cfg):
        return []
    found = read_collapsed()
    where = f"`{REPORT_DIR}` (`python -m pco recipe-check`)"
    if found is None:
        return [f"**Recipe check: none committed at {where}.**", ""]
    if found:
        return [f"**Recipe check: under these training settings at quick's size, "
                f"{', '.join(found)} collapsed to a constant prediction ({where}).**", ""]
    return [f"Recipe check: under these training settings at quick's size no model collapsed "
            f"({where}).", ""]


def claims_part(table) -> list[str]:
    """The paper's three claims: a sentence each and the rows they are built from."""
    from pco.results.claims import ALPHA, POWER, sentences

    return ["## The paper's three claims, on these runs", "",
            "Each claim per test drive and metric, and claims 2 and 3 also pooled over the "
            "held-out drives, each row with its test, n and correction (`pco.results.claims`). "
            "Claims 2 and 3: a paired t-test, over the seeds on a test drive (the two heads of "
            "each DeepPCO run, or runs of the same seed), over (seed, drive) on the held-out "
            "drives. Claim 1: DeepPCO's seeds against each other network's single run, whose "
            "spread is taken as DeepPCO's seeds' (`rival spread allowed`: how many times "
            "DeepPCO's spread the rival's may have before the verdict changes); it holds only "
            "against every other network, and a win of the best of them, picked after the "
            "fact, is Bonferroni-corrected. The rows of a claim are Holm-corrected together. "
            f"A row holds when the corrected p < {ALPHA:g} puts the paper's side lower, does not "
            "hold when it puts it higher, and otherwise the runs cannot tell; `smallest "
            f"detectable` is the difference the design finds with power {POWER:g}.",
            "", *[f"- {line}" for line in sentences(table)], "",
            table.to_markdown(floatfmt=".4f"), ""]


def epoch_choice(cfg) -> str:
    """What each run's best epoch is chosen on, in a few words ('' for nothing: the last):
    ``data.val``'s drives, else the validation tails; never ``data.held_out``'s."""
    if cfg.data.val:
        return f"held-out drives {' and '.join(cfg.data.val)}"
    return "validation tails" if cfg.train.val_fraction > 0 else ""


def validation_name(cfg) -> str:
    """What the trainings hold out to choose on, in a few words ('' for nothing)."""
    if cfg.held_out:
        return f"{len(held_out.drives(cfg))} held-out drives"
    return epoch_choice(cfg)


def validation_text(cfg) -> str:
    """What the validation set is and what it can see, in a sentence or three."""
    if cfg.data.val:
        text = (f"Whole drives {', '.join(cfg.data.val)} of the training set, never trained on "
                f"(`data.val`): streets and speeds the networks have not seen, as on a test "
                "drive; each run's best epoch was chosen on them. `val:` pools their pairs.")
        if cfg.held_out:
            text += (f" `held out:` is the mean over them and {len(cfg.held_out)} more drives of "
                     f"the synthetic world ({', '.join(cfg.held_out)}, `data.held_out`), never "
                     "trained on nor chosen on, of each drive's own t_rel and r_rel: two drives "
                     f"cannot tell settings a few per cent apart, {len(held_out.drives(cfg))} "
                     "can (`pco.studies.held_out`).")
        return text
    return (f"The last {cfg.train.val_fraction:.0%} of each training drive, held out from "
            "training: the same streets and speeds as the training pairs, so they measure "
            "fit more than generalisation.")


def unseen_text(cfg) -> str:
    """What the unseen-style drives are and what they can see that the others cannot."""
    return (f"Drives {', '.join(cfg.unseen)}, each a street and a drive drawn at random "
            "(`pco.data.styles`: speeds, corners, bends, open stretches, buildings, trees and "
            "road type, ranges from KITTI's training drives), never trained on nor chosen on. "
            "Every fixed style of the synthetic world ties a street look to a narrow speed band, "
            "and the held-out drives above reuse the training styles, so a network that reads "
            "the speed off the look of a street scores well on all of them; on these drives no "
            "look it knows tells the speed. Each drive's t_rel, DeepPCO the mean of its seeds, "
            "against the mean-motion predictor, and DeepPCO's speed bias:")


def table_ii_text(cfg) -> list[str]:
    """What Table II's rows are: sub-networks trained alone, or DeepPCO's heads, and why."""
    n = len(cfg.train.seeds)
    if cfg.tables.subnetworks_alone:
        return [f"## Table II: each sub-network trained alone (mean of {n} seeds)", "",
                "Each sub-network trained on its own, on the full 6-DoF target, once per seed, "
                "as the paper did.", ""]
    return [f"## Table II: each sub-network's own output (mean of {n} seeds)", "",
            f"Read from the two heads of the {n} DeepPCO runs (`tables.subnetworks_alone: false`): "
            "the sub-networks share no weight and the loss is a sum over them, so each takes the "
            "steps it would take alone. What couples them: both keep DeepPCO's best epoch, "
            "chosen on the combined prediction's validation loss"
            + f" ({epoch_choice(cfg) or 'none here: the last epoch'})"
            + ", and on a GPU in float16 one gradient scaler serves both." + nested_trunks(cfg), ""]


def nested_trunks(cfg) -> str:
    """Under ``model.translation: flownets_strided`` what Table II compares (docs/tables.md)."""
    if cfg.model.translation != "flownets_strided":
        return ""
    return (" Here the Translation Sub-Network is FlowNetS's six stride-2 layers "
            "(`model.translation: flownets_strided`) and the FlowNet sub-network, from scratch, is "
            "the same encoder with four more stride-1 layers: the two trunks are nested, so "
            "claim 2's rows say how two near-copies differ, not how the paper's two designs do "
            "(no strided control is trained).")


def write_report(cfg, out: Path, tables: dict, minutes: float, device: str,
                 beyond: dict | None = None, flownet: dict | None = None,
                 reused: tuple[int, int] = (0, 0)) -> Path:
    """REPORT.md: our tables beside the paper's, with what the run was; then notebooks 07
    and 08 (``write_beyond``). ``flownet``: what FlowNetS started from -> the trainings;
    ``reused``: (trainings reused from an earlier run, trainings), said beside the total."""
    from pco.evaluation.metrics import COLLAPSE_RATIO

    data = "real KITTI" if cfg.uses_real_kitti else "synthetic KITTI (simulated HDL-64E)"
    md = lambda df: df.to_markdown(floatfmt=".4f")  # noqa: E731
    parts = [
        "# DeepPCO reproduction report", "",
        f"Profile `{cfg.name}` on {data} at `{relative_path(cfg.data_root)}`; device {device}; "
        f"{cfg.encoding.height}x{cfg.encoding.width} panoramic images; networks at width "
        f"{cfg.model.width:g}; {epochs_line(cfg)}; seeds {cfg.train.seeds}; "
        f"total {minutes:.1f} min"
        + (f" (this command; {reused[0]} of {reused[1]} trainings, and what was cached with "
           "them, reused from an earlier one)" if reused[0] else "")
        + f". Generated {datetime.now():%Y-%m-%d %H:%M}.",
        "", *recipe_check_line(cfg),
        "Orientation errors in deg (see `pco/results/paper.py` for how the paper's unit is read). "
        "t_rel is the RMSE pooled over the frames and the three axes (the reading compared "
        "with the paper's numbers), r_rel the same over the three Euler angles; beside t_rel "
        "two other readings of the paper's \"averaged translation RMSE\", each named in its "
        "header: the Euclidean RMSE of each step (sqrt(3) t_rel) and the mean of the three "
        "per-axis RMSEs.", "",
        "**What this reproduction shows**, in sentences built from its tables "
        "(`pco.studies.verdicts`), "
        "so that they change with the numbers:", "", bullet_block(summary(out)), "",
        "## What each model was trained with", "", recipes_markdown(cfg), "",
        *(["FlowNetS, per training:", "", *flownet_markdown(flownet), ""] if flownet else []),
    ]
    if "table_i_validation" in tables:
        parts += [
            f"## Table I on the {validation_name(cfg)} (what the choices are judged on)", "",
            validation_text(cfg) + " The mean-motion predictor outputs the mean relative pose "
            "of the training pairs. The test drives below were never used to decide anything.",
            "", md(tables["table_i_validation"]), ""]
        if "held_out_drives" in tables:
            parts += ["Each held-out drive's t_rel (m), each model the mean of its seeds, with "
                      "its forward motion in the drives table below:", "",
                      md(tables["held_out_drives"]), ""]
        if "table_i_unseen_styles" in tables:
            parts += [f"### Drives of styles no training drive has ({len(cfg.unseen)}, "
                      "`data.unseen`)", "", unseen_text(cfg), "",
                      md(tables["table_i_unseen_styles"]), ""]
        if "speed_bias" in tables:
            parts += ["### The speed bias on every scored drive", "",
                      "DeepPCO's mean predicted forward step minus the true one, the mean of "
                      "its seeds, on each half of each drive (negative: it says the car moved "
                      "less than it did); a bias of b % scales the integrated path by about "
                      "b %, so it alone puts the KITTI metric's t_err near |b| %. The "
                      "mean-motion predictor's, over the whole drive, is what a network that "
                      "reads no motion would say (`pco.evaluation.metrics.forward_bias`):", "",
                      md(tables["speed_bias"]), ""]
    parts += [
        "## Table I: per-frame relative pose RMSE on the test sequences", "",
        "Ours (the mean-motion predictor always outputs the training pairs' mean relative pose; "
        f"a model whose predicted translation spreads less than {COLLAPSE_RATIO:.0%} of the true "
        "one on a drive is marked collapsed there):",
        "", md(tables["table_i"]), "", "The paper's:", "", md(tables["table_i_paper"]), "",
        "### How the test drives differ from the training drives", "",
        f"DeepPCO (the mean of its {len(cfg.train.seeds)} seeds' runs) on each half of each "
        "test drive: its translation error, the mean error of its forward motion (negative: it "
        "says the car moved less than it did), the true forward motion and the share of "
        "panorama pixels holding a return:", "",
        md(tables["test_drive_halves"]), "",
        "Every drive's forward motion and coverage (a drive faster or emptier than the training "
        "drives is one the networks never saw):", "", md(tables["drives"]),
        "", "## KITTI devkit metric: DeepPCO vs a conventional LiDAR odometry", "",
        f"Segments of {cfg.eval.segment_lengths} m. Ours (KISS-ICP in place of LOAM):", "",
        md(tables["kitti_metric"]), "", "The paper's (sequence 04):", "",
        md(tables["kitti_metric_paper"]),
        "", *table_ii_text(cfg),
        md(tables["table_ii"]), "", "The paper's (mean of 5 runs):", "", md(tables["table_ii_paper"]),
        "", "Per seed, Translation sub-network only:", "",
        md(tables["table_ii_runs_translation_subnet"]), "",
        "Per seed, FlowNet orientation sub-network only:", "",
        md(tables["table_ii_runs_flownet_subnet"]),
        "", f"## Table III: single-branch vs two-branch heads ({len(cfg.train.seeds)} seeds each)",
        "", "The single-branch DeepPCO trained once per seed; the two-branch row is Table II's "
        "runs read as DeepPCO reads them (translation from the Translation sub-network, "
        "orientation from the FlowNet one), as the paper's Table III repeats its Table II's "
        "means.", "", md(tables["table_iii"]), "",
        "The paper's:", "", md(tables["table_iii_paper"]), "",
        *claims_part(tables["claims"]),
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
    parts += ["", "Executed notebooks are in `notebooks/` (an HTML export of each beside them in "
              "the run's folder; a published copy keeps the notebooks only); every table as "
              "Markdown and CSV in `tables/`."]
    path = out / "REPORT.md"
    atomic_text(path, "\n".join(parts) + "\n")
    return path
