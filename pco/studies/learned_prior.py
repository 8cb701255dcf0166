"""DeepPCO's pose as KISS-ICP's initial guess, where constant velocity errs (notebook 07).

The paper leaves open whether the learned odometry helps a geometric one. KISS-ICP
starts each registration from the last motion repeated; this study compares three
odometries on the same scans:

    deeppco             DeepPCO alone: its relative poses integrated
    kiss-icp            KISS-ICP with its constant-velocity guess
    kiss-icp + deeppco  KISS-ICP starting each scan from DeepPCO's relative pose
                        (``pco.evaluation.guesses.guided_kiss_icp``)
    kiss-icp two guesses  KISS-ICP registering from both guesses and keeping the one that
                        fits its local map better (``pco.evaluation.guesses.two_guess_kiss_icp``,
                        settings ``prior.fit``, ``prior.trigger``, ``prior.margin``)

on the drives where the constant-velocity guess is wrong: a test drive with every
k-th scan kept (``prior.skips``: larger, uneven motions), and the simulator's
scenarios (``pco.data.synthetic.SCENARIOS``: hard braking, sharp turns at speed, a
featureless stretch). Each gets the KITTI devkit t_err / r_err, the frames whose
relative pose errs more than ``prior.max_t_m`` or ``prior.max_r_deg`` (registration
failures) and frames per second. Results are cached beside the DeepPCO run.
"""

from __future__ import annotations

import copy
import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from pco.config.profile import Config, work_root
from pco.data.kitti import KittiOdometry
from pco.geometry import from_6dof, integrate, inverse, relative_poses, rotation_angle

METHODS = ("deeppco", "kiss-icp", "kiss-icp + deeppco", "kiss-icp two guesses")
#: the methods that register with KISS-ICP (one run each, ``icp_jobs``)
ICP_METHODS = METHODS[1:]
TWO_GUESS = METHODS[-1]


@dataclass(frozen=True)
class Drive:
    """One drive of the study: a sequence of a dataset, every ``skip``-th scan kept."""

    name: str  # "10, every 3rd scan", "braking"
    cfg: Config  # its data_root is where the scans are
    sequence: str
    skip: int = 1

    @property
    def key(self) -> str:
        """A file-name-safe label."""
        return _key(self.cfg.data_root, self.sequence, self.skip)

    def scans(self) -> KittiOdometry:
        return KittiOdometry(self.cfg.data_root, self.sequence, frames=slice(None, None, self.skip))


def scenario_root(cfg: Config, scenario: str) -> Path:
    """Where the scenario drive of a profile is simulated: ``data/<scenario>-<profile>``."""
    return work_root() / "data" / f"{scenario}-{cfg.name}"


def drives(cfg: Config, progress: bool = False) -> list[Drive]:
    """The study's drives: each ``prior.sequences`` drive at each skip, then each scenario
    (simulated here if missing, with the profile's sensor and seed)."""
    from pco.data.synthetic import simulate_scenarios

    out = [Drive(f"{seq}, every {ordinal(k)} scan" if k > 1 else f"{seq}, every scan", cfg, seq, k)
           for seq in cfg.prior.sequences for k in cfg.prior.skips]
    roots = {scenario: scenario_root(cfg, scenario) for scenario in cfg.prior.scenarios}
    simulate_scenarios(roots, cfg.prior.scenario_sequence, frames=cfg.prior.scenario_frames,
                       sensor=cfg.sensor, seed=cfg.data.seed, progress=progress)
    for scenario, root in roots.items():
        scfg = copy.deepcopy(cfg)
        scfg.data.kitti_root, scfg.data.synthetic_root = None, str(root)
        out.append(Drive(scenario, scfg, cfg.prior.scenario_sequence))
    return out


def _key(root, sequence: str, skip: int) -> str:
    return f"{Path(root).name}-{sequence}-skip{skip}"


def drive_keys(cfg: Config) -> list[str]:
    """The ``Drive.key`` of each of ``drives(cfg)``, in its order, simulating nothing."""
    keys = [_key(cfg.data_root, seq, k) for seq in cfg.prior.sequences for k in cfg.prior.skips]
    return keys + [_key(scenario_root(cfg, sc), cfg.prior.scenario_sequence, 1)
                   for sc in cfg.prior.scenarios]


def ordinal(k: int) -> str:
    """2 -> 2nd, 3 -> 3rd, 5 -> 5th."""
    last = k % 10 if k % 100 not in (11, 12, 13) else 0  # 11th, 12th, 13th
    return f"{k}{ {1: 'st', 2: 'nd', 3: 'rd'}.get(last, 'th')}"


def frame_errors(gt_poses: np.ndarray, est_poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per frame: the translation (m) and rotation (deg) of inv(gt_rel) @ est_rel."""
    err = inverse(relative_poses(gt_poses)) @ relative_poses(est_poses)
    return np.linalg.norm(err[:, :3, 3], axis=1), np.degrees(rotation_angle(err))


def failures(gt_poses, est_poses, max_t_m: float = 0.5, max_r_deg: float = 2.0) -> int:
    """Frames whose relative pose errs more than ``max_t_m`` or ``max_r_deg``."""
    t, r = frame_errors(gt_poses, est_poses)
    return int(np.sum((t > max_t_m) | (r > max_r_deg)))


def deeppco_motions(model, drive: Drive) -> tuple[np.ndarray, float]:
    """DeepPCO's relative pose of each consecutive pair of the drive (as 4x4), and its
    pairs per second (the forward passes on the encoded cache)."""
    from pco.evaluation.experiments import predict_sequence
    from pco.training.dataset import build_cache

    build_cache(drive.cfg, "panoramic", [drive.sequence])  # encoding is not timed
    start = time.perf_counter()
    pred = predict_sequence(model, drive.cfg, "deeppco", drive.sequence, skip=drive.skip)
    return from_6dof(pred), len(pred) / (time.perf_counter() - start)


def two_guess(cfg: Config):
    """The profile's two-guess settings (``prior.fit``, ``.trigger``, ``.margin``, ``.floor``)."""
    from pco.evaluation.guesses import TwoGuess

    return TwoGuess(cfg.prior.fit, cfg.prior.trigger, cfg.prior.margin, cfg.prior.floor)


def icp_jobs(cfg: Config, drive: Drive, motions: np.ndarray,
             methods=ICP_METHODS) -> dict[str, dict]:
    """The KISS-ICP runs of a drive (``run_kiss_icp_jobs``) by method, of ``methods`` only:
    its own constant-velocity guess (with every scan kept, the evaluation's run of the same
    scans where it has one), DeepPCO's ``motions`` as the guess, and both guesses
    (``two_guess``). Where the plain run is wanted and not kept, it runs beside the
    two-guess one (``run_kiss_icp(beside=True)``): one pass over the scans, which shares its
    registrations until the two-guess run first keeps DeepPCO's."""
    from pco.evaluation.icp import icp_job, kept_run

    job = icp_job(drive.cfg, drive.sequence, len(motions) + 1)
    if drive.skip > 1:
        job.update(frames=slice(None, None, drive.skip), keep=None)
    jobs = {"kiss-icp": job, "kiss-icp + deeppco": {**job, "guesses": motions, "keep": None},
            TWO_GUESS: {**job, "guesses": motions, "two_guess": two_guess(cfg)}}
    jobs = {m: j for m, j in jobs.items() if m in methods}
    two = jobs.get(TWO_GUESS)
    if two is not None:
        two["keep"] = None  # its poses are kept with the study's results
        if "kiss-icp" in jobs and kept_run(job) is None:
            two.update(beside=True, keep=job["keep"])  # and the plain run's where it was
            del jobs["kiss-icp"]
    return jobs


def score(cfg: Config, scans: KittiOdometry, poses: dict, fps: dict) -> dict:
    """method -> metrics (t_err %, r_err deg/100 m, t_rel m, r_rel deg, failures, frames,
    fps) and poses, of each of ``poses``' trajectories on a drive's ``scans`` (first pose at
    the ground truth's)."""
    from pco.evaluation.metrics import evaluate_trajectory

    gt, out = scans.poses, {}
    for method in poses:
        est = gt[0] @ poses[method]
        m = evaluate_trajectory(gt, est, Tr=scans.Tr, lengths=cfg.eval.segment_lengths)
        out[method] = {"t_err_pct": m["t_err_pct"], "r_err_deg_per_100m": m["r_err_deg_per_100m"],
                       "t_rel_m": m["t_rel_m"], "r_rel_deg": m["r_rel_deg"],
                       "failures": failures(gt, est, cfg.prior.max_t_m, cfg.prior.max_r_deg),
                       "frames": len(gt), "fps": fps[method], "poses": est}
    return out


def study(cfg: Config, run_dir: Path, progress: bool = False) -> tuple[list[dict], dict]:
    """Every drive of ``drives(cfg)``: (table rows, {drive name: {method: poses}}).

    Each drive's result is kept in ``run_dir/prior/`` and reused while it is newer than
    the run's weights and the drive's scans; a method it lacks (or a two-guess result of
    other settings) is computed alone. The KISS-ICP runs still missing run two at a time
    (``run_kiss_icp_jobs``: its frames per second are one process's, on one core).
    """
    from pco.evaluation.experiments import write_json
    from pco.evaluation.icp import run_kiss_icp_jobs
    from pco.training.runs import load_model

    folder = Path(run_dir) / "prior"
    folder.mkdir(exist_ok=True)
    every = drives(cfg, progress=progress)
    scans = {d.name: d.scans() for d in every}  # each drive's poses read once
    path = {d.name: folder / f"{d.key}.json" for d in every}
    weights = (Path(run_dir) / "best.pt").stat().st_mtime
    settings = asdict(two_guess(cfg))

    def kept(d) -> dict:
        newer = max(weights, scans[d.name].files[-1].stat().st_mtime)
        fresh = path[d.name].is_file() and path[d.name].stat().st_mtime >= newer
        result = json.loads(path[d.name].read_text()) if fresh else {}
        if result.get(TWO_GUESS, {}).get("settings") != settings:
            result.pop(TWO_GUESS, None)
        return result

    results = {d.name: kept(d) for d in every}
    todo = [d for d in every if set(METHODS) - set(results[d.name])]
    if todo:
        model = load_model(run_dir)
        motions = {d.name: deeppco_motions(model, d) for d in todo}
        jobs = {d.name: icp_jobs(cfg, d, motions[d.name][0], set(METHODS) - set(results[d.name]))
                for d in todo}
        done = iter(run_kiss_icp_jobs([j for d in todo for j in jobs[d.name].values()],
                                      progress=progress))
        for d in todo:
            ran = {m: next(done) for m in jobs[d.name]}
            if "plain" in ran.get(TWO_GUESS, (None, {}))[1]:  # run beside the two-guess one
                ran["kiss-icp"] = (ran[TWO_GUESS][1]["plain"]["poses"], ran[TWO_GUESS][1]["plain"])
            guess, model_fps = motions[d.name]
            poses = {"deeppco": integrate(guess), **{m: p for m, (p, _) in ran.items()}}
            # a guess from DeepPCO costs one DeepPCO pass per frame on top of ICP
            fps = {"deeppco": model_fps, **{
                m: st["frames_per_s"] if m == "kiss-icp"
                else 1 / (1 / st["frames_per_s"] + 1 / model_fps) for m, (_, st) in ran.items()}}
            scored = {m: {**v, "poses": v["poses"].tolist()}
                      for m, v in score(cfg, scans[d.name], poses, fps).items()}
            if TWO_GUESS in ran:
                stats = ran[TWO_GUESS][1]
                scored[TWO_GUESS].update(settings=settings, tried=stats["tried"],
                                         kept=stats["kept"], fits=stats.get("fits", []))
            results[d.name] = {**results[d.name], **scored}
            write_json(path[d.name], results[d.name])
    rows, trajectories = [], {}
    for drive in every:
        result = results[drive.name]
        gt = scans[drive.name].poses
        speed = np.linalg.norm(relative_poses(gt)[:, :3, 3], axis=1)
        trajectories[drive.name] = {"ground truth": gt,
                                    **{m: np.asarray(result[m]["poses"]) for m in METHODS}}
        for method in METHODS:
            r = result[method]
            rows.append({"drive": drive.name, "skip": drive.skip,
                         "m/frame": float(speed.mean()), "method": method,
                         **{k: r[k] for k in ("t_err_pct", "r_err_deg_per_100m", "t_rel_m",
                                              "r_rel_deg", "failures", "frames", "fps")}})
    return rows, trajectories


def learned_kept(run_dir: Path, every: list[Drive]) -> dict[str, dict]:
    """drive name -> {"tried", "kept", "frames"}: on how many scans of each of ``every``
    (``drives``) the two-guess KISS-ICP registered from DeepPCO's guess too, and kept that
    registration (``study``'s results)."""
    out = {}
    for d in every:
        result = json.loads((Path(run_dir) / "prior" / f"{d.key}.json").read_text())[TWO_GUESS]
        out[d.name] = {k: result[k] for k in ("tried", "kept", "frames")}
    return out


def failures_by_skip(rows: list[dict], sequence: str, method: str) -> dict[int, int]:
    """skip -> registration failures of ``method`` on the skip sweep of ``sequence``."""
    return {r["skip"]: r["failures"] for r in sorted(rows, key=lambda r: r["skip"])
            if r["method"] == method and r["drive"].startswith(f"{sequence},")}


def failing_skip(rows: list[dict], sequence: str, method: str) -> int | None:
    """The smallest frame skip at which ``method`` fails more frames than with every scan
    kept on the skip sweep of ``sequence`` (None: at no skip studied)."""
    counts = failures_by_skip(rows, sequence, method)
    base = counts.get(1, 0)
    return next((k for k, n in counts.items() if k > 1 and n > base), None)
