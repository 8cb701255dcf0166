"""What a reproduction will cost, before it writes anything: trainings, time, disk, device.

``python -m pco reproduce`` prints this first screen and stops when the disk it needs
exceeds the free space; ``--dry-run`` prints it and stops anyway::

    plan = make_plan(cfg, device)      # reads what exists, times each model, writes nothing
    print(plan.first_screen())
    plan.check_disk()                  # PlanError naming the folder and both sizes

Time: the trainings are timed here (``pco.training.costs``): each planned model takes a few
optimizer steps on random tensors of its own input shape, in the trainer's precision and
with its Adam (``pco.training.train.train_one_epoch``), after untimed warm-up steps; its epochs
cost its training samples (augmented copies included) at that rate. Sample counts come
from the frame counts, so no cache is needed. The other steps (``other_seconds``) count
what they still have to do (scans to simulate and encode, KISS-ICP frames of the
evaluation and of notebooks 07-08, notebooks) at the rates a quick reproduction measured
on a 2-core CPU: an estimate, not a promise.

Disk: the bytes of each scan (the simulated sensor's rays that return, 16 bytes a point),
of each encoded scan, and of each run's weights (``best.pt`` and ``checkpoint.pt``; the
optimizer state a running training also holds is counted as headroom), from the sizes of
the profile. Only what is not there yet counts.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass, field
from pathlib import Path

from pco.config.profile import (PROJECT_ROOT, Config, for_model, relative_path,  # noqa: F401
                                work_root)
from pco.training.costs import frame_counts, time_model, training_samples


#: fraction of the simulated rays that return a point (dropout 5 %, sky above the horizon):
#: 0.92 of 64 x 1024 rays per scan on the quick drives (58-61k points, ``pco simulate``)
RETURN_FRACTION = 0.92
POINT_BYTES = 16  # x, y, z, reflectance as float32 (KITTI's .bin)
RESULTS_BYTES = 30 * 2**20  # REPORT.md, tables, figures and executed notebooks (measured: < 20 MB)
ASK_SECONDS = 3600  # on a terminal, ask before a run estimated longer than this
#: the steps the plan does not time, at the rates of a quick reproduction on a 2-core CPU
#: (AMD EPYC, AVX2, float32: docs/speed.md); a faster machine takes less
SIMULATED_PER_S = 25.0  # scans, two simulator processes (2,200 scans in 89 s)
ENCODED_PER_S = 160.0  # scans of one encoding or corruption (all of quick's in the run)
ICP_FRAMES_PER_S = 6.0  # one KISS-ICP process with its own guess (4,400 corrupted scans: 6.3)
GUIDED_FRAMES_PER_S = 2.2  # ... from DeepPCO's guess, its passes included (1,136 scans: 2.2)
ICP_PROCESSES = 2  # the studies run two at a time (pco.evaluation.icp.run_kiss_icp_jobs)
NOTEBOOK_SECONDS = 15.0  # each of notebooks 01-08, its trainings done (120 s for eight, alone)
NOTEBOOK_PROCESSES = 2  # executed two at a time (pco.report.notebooks.run_notebooks)
ASK_BYTES = 5 * 2**30  # ... or writing more than this


class PlanError(RuntimeError):
    """The reproduction cannot start: not enough disk, or the user said no."""


@dataclass
class Training:
    """One training of the plan: a model at a seed, and what it costs."""

    model: str
    seed: int
    epochs: int
    samples: int  # per epoch, augmented copies included (DeepVO: windows)
    status: str  # "train", "resume" or "reuse"
    precision: str = "float32"
    samples_per_s: float | None = None
    parameters: int = 0  # weights and buffers, 4 bytes each on disk
    flownet: str | None = None  # what its FlowNetS starts from (weights_line); None: none

    @property
    def seconds(self) -> float:
        if self.status == "reuse" or not self.samples_per_s:
            return 0.0
        return self.samples * self.epochs / self.samples_per_s


@dataclass
class Plan:
    cfg: Config
    device: str
    trainings: list[Training] = field(default_factory=list)
    disk: dict[str, int] = field(default_factory=dict)  # what -> bytes still to be written
    headroom: int = 0  # bytes held while a run trains (its optimizer state), freed at its end
    free: int = 0  # bytes free where the files go
    where: Path = PROJECT_ROOT  # the folder whose disk holds data/, cache/, runs/
    scans_to_simulate: int = 0
    other: dict[str, float] = field(default_factory=dict)  # step -> seconds (other_seconds)
    frames: dict[str, int] = field(default_factory=dict)  # sequence -> scans (frame_counts)
    freed: int = 0  # bytes of scans removed again once encoded (data.cache_only)

    @property
    def seconds(self) -> float:
        """The trainings' seconds (timed here)."""
        return sum(t.seconds for t in self.trainings)

    @property
    def total_seconds(self) -> float:
        """The whole reproduction: the trainings and every other step."""
        return self.seconds + sum(self.other.values())

    @property
    def bytes(self) -> int:
        return sum(self.disk.values())

    def check_disk(self) -> None:
        """PlanError when the files to write (and one run's headroom) exceed the free space."""
        need = self.bytes + self.headroom
        if need > self.free:
            raise PlanError(f"not enough disk at {self.where}: this reproduction writes about "
                            f"{_size(need)} ({', '.join(f'{k} {_size(v)}' for k, v in self.disk.items())}"
                            f"), {_size(self.free)} is free. Free some space, or choose a smaller "
                            "profile (--profile quick or tiny).")

    def questions(self) -> list[str]:
        """Why to ask before starting, one reason each: a long or large run, and the exact
        networks about to train FlowNetS from scratch where the paper starts from FlowNet."""
        reasons = []
        if self.total_seconds > ASK_SECONDS or self.bytes > ASK_BYTES:
            reasons.append(f"this run takes about {self.total_seconds / 3600:.1f} h and writes "
                           f"{self.bytes / 2**30:.1f} GB")
        from pco.models import FROM_SCRATCH

        scratch = [t for t in self.trainings if t.status != "reuse" and t.flownet == FROM_SCRATCH]
        if scratch and self.cfg.model.width == 1.0:  # the only width pretrained weights fit
            reasons.append(f"{len(scratch)} training{'s' * (len(scratch) != 1)} start FlowNetS "
                           "from scratch (no "
                           "--flownet-weights: the paper starts from pretrained FlowNet)")
        return reasons

    def needs_asking(self) -> bool:
        """A reason to ask (``questions``): on a terminal, ask before starting."""
        return bool(self.questions())

    def first_screen(self) -> str:
        from pco.models import FROM_SCRATCH

        cfg = self.cfg
        data = ("real KITTI" if cfg.uses_real_kitti else "synthetic KITTI (simulated HDL-64E)")
        lines = [f"pco reproduce: profile '{cfg.name}' on {data} at {relative_path(cfg.data_root)}"]
        if self.frames:
            lines.append("scans: " + ", ".join(f"{s} {n}" for s, n in self.frames.items()))
        lines += [f"device: {self.device}",
                  f"disk: {_size(self.bytes)} to write ("
                  + ", ".join(f"{k} {_size(v)}" for k, v in self.disk.items())
                  + f"), {_size(self.free)} free at {self.where}"
                  + (f"; {_size(self.freed)} of scans removed again once encoded "
                     "(data.cache_only)" if self.freed else ""),
                  "", f"{'training':<24}{'seed':>5}{'epochs':>7}{'samples':>9}{'precision':>10}"
                  f"{'samples/s':>10}{'min':>9}  {'FlowNetS':<11}status"]
        for t in self.trainings:
            rate = f"{t.samples_per_s:.0f}" if t.samples_per_s else "-"
            start = "-" if t.flownet is None else (
                "scratch" if t.flownet == FROM_SCRATCH else "pretrained")
            lines.append(f"{t.model:<24}{t.seed:>5}{t.epochs:>7}{t.samples:>9}{t.precision:>10}"
                         f"{rate:>10}{t.seconds / 60:>9.1f}  {start:<11}{t.status}")
        todo = [t for t in self.trainings if t.status != "reuse"]
        lines += ["", f"time: about {self.seconds / 60:.0f} min for the {len(todo)} of "
                  f"{len(self.trainings)} trainings not finished yet (timed here)"]
        if self.other:
            lines.append(f"      about {self.total_seconds / 60:.0f} min in all, with "
                         + ", ".join(f"{k} {v / 60:.1f}" for k, v in self.other.items())
                         + " min (at a 2-core CPU's rates)")
        lines += self.flownet_lines()
        if self.scans_to_simulate:
            lines.append(f"data: {self.scans_to_simulate} scans to simulate first")
        return "\n".join(lines)


    def flownet_lines(self) -> list[str]:
        """Per start of FlowNetS, the trainings that take it: ``FlowNetS: pretrained from
        FILE (sha256 ...)`` or ``FlowNetS: from scratch (...)``, with their names."""
        starts: dict[str, list[str]] = {}
        for t in self.trainings:
            if t.flownet is not None:
                starts.setdefault(t.flownet, []).append(f"{t.model} {t.seed}")
        return [f"{line}: {', '.join(names)}" for line, names in starts.items()]


def _size(n: float) -> str:
    for unit, scale in (("GB", 2**30), ("MB", 2**20), ("kB", 2**10)):
        if n >= scale:
            return f"{n / scale:.1f} {unit}"
    return f"{int(n)} B"


def planned_runs(cfg: Config) -> list[tuple[str, int]]:
    """(model, seed) of every training the tables need, DeepPCO first.

    DeepPCO once per seed; Table II's two sub-networks once per seed each when trained
    alone (``tables.subnetworks_alone``), else read out of the DeepPCO runs
    (``pco.evaluation.experiments.SUBNETWORKS``); Table III's single-branch design once per seed, as
    DeepPCO; the other Table I models and the corruption-augmented DeepPCO of notebook 08
    once, at ``train.seed``.
    """
    from pco.evaluation import experiments as ex

    seeds = list(dict.fromkeys((cfg.train.seed, *cfg.train.seeds)))
    runs = [("deeppco", seed) for seed in seeds]
    if cfg.tables.subnetworks_alone:
        runs += [(m, seed) for m in ex.TABLE_II_MODELS for seed in cfg.train.seeds]
    runs += [(m, cfg.train.seed) for m in ex.TABLE_I_MODELS]
    runs += [("deeppco_single_branch", seed) for seed in cfg.train.seeds]  # Table III
    runs += [(m, cfg.train.seed) for m in ex.BEYOND_MODELS]  # notebook 08
    return list(dict.fromkeys(runs))


def _encoded_bytes(cfg: Config, encoding: str) -> int:
    import numpy as np

    from pco.encodings import output_spec
    from pco.training.dataset import STORE_DTYPE

    shape, dtype = output_spec(encoding, cfg)
    return int(np.prod(shape)) * np.dtype(STORE_DTYPE.get(encoding, dtype)).itemsize


def scans_to_simulate(cfg: Config, frames: dict[str, int]) -> int:
    """Scans the simulator still has to write: those of every incomplete synthetic sequence."""
    if cfg.uses_real_kitti:
        return 0
    from pco.data.synthetic import MANIFEST

    return sum(cfg.data.frames for seq in cfg.drives
               if not (Path(cfg.data_root) / "sequences" / seq / MANIFEST).is_file()
               or frames[seq] < cfg.data.frames)


def missing_caches(cfg: Config, frames: dict[str, int], trainings: list[Training]
                   ) -> list[tuple[str, str, object, int]]:
    """(encoding, sequence, corruption or None, scans) of every encoded cache not on disk yet:
    the tables', and those of notebooks 07 (scenario drives) and 08 (corrupted training
    drives of the augmented model, corrupted test drives)."""
    from pco.models import ENCODING
    from pco.studies.robustness import levels
    from pco.training.dataset import cache_stem
    from pco.training.training_data import corrupted_training_caches

    wanted = [(encoding, seq, None) for encoding in sorted(set(ENCODING.values()))
              for seq in frames]
    wanted += corrupted_training_caches(cfg, [t.model for t in trainings])
    wanted += [("panoramic", seq, c) for c in levels(cfg) for seq in cfg.robustness.sequences]
    out = [("panoramic", f"{sc} {cfg.prior.scenario_sequence}", None, cfg.prior.scenario_frames)
           for sc in _scenarios_to_simulate(cfg)]
    for encoding, seq, corruption in dict.fromkeys(wanted):
        try:
            stem = cache_stem(cfg, encoding, seq, corruption)[0]
            if (cfg.cache_dir / f"{stem}.npy").is_file():
                continue
        except Exception:  # noqa: BLE001 - no data yet: nothing cached either
            pass
        out.append((encoding, seq, corruption, frames[seq]))
    return out


def _scenarios_to_simulate(cfg: Config) -> list[str]:
    """Notebook 07's scenario drives not simulated yet (simulated once, then kept)."""
    from pco.studies.learned_prior import scenario_root

    return [sc for sc in cfg.prior.scenarios if not (
        scenario_root(cfg, sc) / "sequences" / cfg.prior.scenario_sequence / "velodyne").is_dir()]


def scan_bytes(cfg: Config) -> float:
    """The bytes of one simulated scan: the sensor's rays that return, 16 bytes a point."""
    return cfg.sensor.beams * cfg.sensor.azimuth_steps * RETURN_FRACTION * POINT_BYTES


def disk_estimate(cfg: Config, frames: dict[str, int], trainings: list[Training]
                  ) -> tuple[dict[str, int], int]:
    """({"data", "caches", "runs", "results"} -> bytes not yet on disk, headroom bytes):
    the scans still to simulate (notebook 07's scenario drives included), the caches still
    to encode (``missing_caches``) and the weights of the trainings still to run."""
    scan = scan_bytes(cfg)
    scenarios = len(_scenarios_to_simulate(cfg)) * cfg.prior.scenario_frames
    data = (scans_to_simulate(cfg, frames) + scenarios) * scan
    caches = sum(n * (_encoded_bytes(cfg, encoding) + 128)  # + poses (4x4 float64)
                 for encoding, _, _, n in missing_caches(cfg, frames, trainings))
    weights = [4 * t.parameters for t in trainings if t.status != "reuse"]
    runs = 2 * sum(weights)  # best.pt and the last weights in checkpoint.pt
    headroom = 2 * max(weights, default=0)  # Adam's two moments while a run trains
    return ({"data": int(data), "caches": int(caches), "runs": int(runs),
             "results": RESULTS_BYTES}, int(headroom))


def freed_estimate(cfg: Config, frames: dict[str, int]) -> int:
    """Bytes of scans ``data.cache_only`` removes once encoded: those on disk of its drives
    not pruned yet (counted), and those still to simulate (``scan_bytes`` each)."""
    from pco.data import KittiError, KittiOdometry, cache_only_drives

    scan = scan_bytes(cfg)
    freed = 0
    for seq in cache_only_drives(cfg):
        try:
            kitti = KittiOdometry(cfg.data_root, seq)
        except KittiError:  # not simulated yet
            freed += cfg.data.frames * scan
            continue
        if kitti.pruned is None:
            freed += sum(f.stat().st_size for f in kitti.files)
    return int(freed)


def icp_frames(cfg: Config, frames: dict[str, int], trainings: list[Training]
               ) -> tuple[int, int]:
    """(frames KISS-ICP registers from its own guess, from DeepPCO's) still to run: the
    evaluation's test drives, notebook 08's corrupted drives, notebook 07's drives (all of
    them unless DeepPCO's run is reused with its study kept), each of those twice from
    DeepPCO's guess: the guided run and the two-guess one (only that where a kept result
    lacks it or holds other settings). A study's run of a whole uncorrupted test drive (or
    of its first scans) from its own guess is the evaluation's (``icp_job``)."""
    import math

    from pco.evaluation import experiments as ex
    from pco.evaluation.icp import is_kept, poses_path
    from pco.studies.learned_prior import drive_keys
    from pco.studies.robustness import icp_path, levels

    test = set(cfg.data.test)
    own = sum(frames[s] for s in test if not is_kept(poses_path(cfg, s, frames[s])))
    for seq in cfg.robustness.sequences:
        n = min(frames[seq], cfg.robustness.icp_frames or frames[seq])
        shared = seq in test  # the first n scans' poses are those of the evaluation's run
        own += n * sum(not icp_path(cfg, seq, n, name).is_file()
                       for name in ["clean"] * (not shared) + [c.name for c in levels(cfg)])
    drives = [(seq, k, math.ceil(frames[seq] / k))
              for seq in cfg.prior.sequences for k in cfg.prior.skips]
    drives += [(None, 1, cfg.prior.scenario_frames)] * len(cfg.prior.scenarios)
    first = next((t for t in trainings if t.model == "deeppco" and t.seed == cfg.train.seed), None)
    if first is not None and first.status == "reuse":
        run, _ = ex.run_status(cfg, "deeppco", cfg.train.seed)
        paths = [Path(run) / "prior" / f"{key}.json" for key in drive_keys(cfg)]
        lacking = [n for (*_, n), p in zip(drives, paths)
                   if p.is_file() and not _has_two_guess(cfg, p)]
        drives = [d for d, p in zip(drives, paths) if not p.is_file()]
    else:
        lacking = []
    guided = 2 * sum(n for *_, n in drives) + sum(lacking)
    return own + sum(n for seq, k, n in drives if not (seq in test and k == 1)), guided


def _has_two_guess(cfg: Config, path: Path) -> bool:
    """Whether a drive's kept study result (``learned_prior.study``) holds the two-guess run
    at the profile's settings."""
    import json
    from dataclasses import asdict

    from pco.studies.learned_prior import TWO_GUESS, two_guess

    try:
        kept = json.loads(path.read_text()).get(TWO_GUESS, {})
    except (ValueError, AttributeError):  # not a study's result: computed again
        return False
    return kept.get("settings") == asdict(two_guess(cfg))


def other_seconds(cfg: Config, frames: dict[str, int], trainings: list[Training]
                  ) -> dict[str, float]:
    """Seconds of the steps besides the trainings, at a 2-core CPU's rates (above): data,
    caches, KISS-ICP (evaluation and notebooks 07-08), notebooks."""
    scans = scans_to_simulate(cfg, frames) + len(_scenarios_to_simulate(cfg)) * cfg.prior.scenario_frames
    encoded = sum(n for *_, n in missing_caches(cfg, frames, trainings))
    own, guided = icp_frames(cfg, frames, trainings)
    icp = (own / ICP_FRAMES_PER_S + guided / GUIDED_FRAMES_PER_S) / ICP_PROCESSES
    from pco.report.notebooks import course_notebooks

    return {"data": scans / SIMULATED_PER_S, "caches": encoded / ENCODED_PER_S,
            "KISS-ICP": icp,
            "notebooks": len(course_notebooks(1, 8)) * NOTEBOOK_SECONDS / NOTEBOOK_PROCESSES}


def free_space(path: Path) -> tuple[int, Path]:
    """Free bytes on the disk that holds ``path`` (its nearest existing folder)."""
    path = Path(path).resolve()
    while not path.exists():
        path = path.parent
    return shutil.disk_usage(path).free, path


def make_plan(cfg: Config, device, device_name: str | None = None, fresh: bool = False) -> Plan:
    """Every training with its status and cost, and the disk it writes; writes nothing.

    ``fresh``: runs and caches will be dropped first, so nothing counts as reused."""
    from pco.evaluation import experiments as ex
    from pco.models import flownet_start

    frames = frame_counts(cfg)
    missing = scans_to_simulate(cfg, frames)
    timed: dict[str, tuple[float, str, int]] = {}
    trainings = []
    for model, seed in planned_runs(cfg):
        mcfg = for_model(cfg, model)
        status = "train"
        if not missing and not fresh:  # runs of data still to be made cannot be reused
            run, done = ex.run_status(cfg, model, seed)
            status = "reuse" if done else ("resume" if run is not None else "train")
        if model not in timed:
            timed[model] = time_model(cfg, model, device)
        rate, precision, params = timed[model]
        trainings.append(Training(model, seed, mcfg.train.epochs,
                                  training_samples(cfg, model, frames), status, precision,
                                  rate, params, flownet_start(model, mcfg.train.flownet_weights)))
    disk, headroom = disk_estimate(cfg, frames, trainings)
    free, where = free_space(work_root())
    return Plan(cfg, device_name or str(device), trainings, disk, headroom, free, where,
                missing, other_seconds(cfg, frames, trainings), frames,
                freed_estimate(cfg, frames))
