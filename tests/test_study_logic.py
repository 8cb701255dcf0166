"""The two studies' own bookkeeping (notebooks 07 and 08) with KISS-ICP, the models and the
metrics replaced by fakes whose answers are known: which result lands in which row, what is
cached and what is computed again."""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from pco.config.profile import load_config
from pco.geometry import from_6dof, integrate
from pco.studies import learned_prior, robustness


def _steps(n, forward):
    return from_6dof(np.tile([forward, 0.0, 0.0, 0.0, 0.0, 0.0], (n, 1)))


class _Scans:
    """A drive's scans as the study reads them: ground truth from x = 5 m, ``step`` m a frame."""

    def __init__(self, folder: Path, n: int, step: float):
        start = np.eye(4)
        start[0, 3] = 5.0
        self.poses, self.Tr = start @ integrate(_steps(n - 1, step)), "Tr of 10"
        self.files = [folder / "000000.bin"]
        self.files[0].write_bytes(b"scan")


@pytest.fixture
def prior_study(tmp_path, monkeypatch):
    """``learned_prior.study`` on two hand-made drives of 5 scans (every scan, every 2nd):
    DeepPCO steps 10 % too long, plain KISS-ICP exact, guided KISS-ICP 1 m off at the end,
    the two-guess one 0.25 m (run beside the plain one, which it then hands back)."""
    from pco.evaluation import icp

    # a home of its own: no kept KISS-ICP run of another test or session is found
    monkeypatch.setenv("PCO_HOME", str(tmp_path / "home"))
    cfg = load_config("tiny", {"prior.max_r_deg": 1.0})
    scans = {"10, every scan": _Scans(tmp_path, 5, 1.0), "10, every 2nd scan": _Scans(tmp_path, 5, 2.0)}

    @dataclass(frozen=True)
    class Drive(learned_prior.Drive):
        def scans(self):
            return scans[self.name]

    every = [Drive(name, cfg, "10", skip) for name, skip in
             (("10, every scan", 1), ("10, every 2nd scan", 2))]
    calls = {"jobs": [], "models": 0, "progress": []}

    def motions(model, drive):
        assert model == "model"
        step = {1: 1.0, 2: 2.0}[drive.skip]
        out = _steps(4, 1.1 * step)
        out[-1] = out[-1] @ from_6dof(np.array([0, 0, 0, 0, 0, np.radians(1.5)]))  # turned
        return out, 20.0  # 20 pairs per second

    def kiss_icp(jobs, progress):
        calls["jobs"].append(jobs)
        calls["progress"].append(progress)
        out = []
        for job in jobs:
            step = job["frames"].step or 1
            poses = integrate(_steps(4, float(step)))
            if "two_guess" in job:
                stats = {"frames_per_s": 8.0, "tried": 2, "kept": 1}
                if job.get("beside"):
                    stats["plain"] = {"poses": poses.copy(), "frames_per_s": 10.0}
                poses[-1, 0, 3] += 0.25  # the last step 0.25 m too long: no failure
                out.append((poses, stats))
            elif "guesses" in job:
                poses[-1, 0, 3] += 1.0  # the last step 1 m too long
                out.append((poses, {"frames_per_s": 5.0}))
            else:
                out.append((poses, {"frames_per_s": 10.0}))
        return out

    def trajectory(gt, est, Tr, lengths):  # "drift": where the estimate ends
        assert Tr == "Tr of 10" and lengths == cfg.eval.segment_lengths
        assert any(gt is s.poses for s in scans.values())
        end = float(est[-1, 0, 3])
        return {"t_err_pct": end, "r_err_deg_per_100m": end + 100, "t_rel_m": float(len(est)),
                "r_rel_deg": end + 200, "ate": 0.0}

    def drives(c, progress):
        assert c is cfg
        calls["progress"].append(progress)
        return every

    monkeypatch.setattr(learned_prior, "drives", drives)
    monkeypatch.setattr(learned_prior, "deeppco_motions", motions)
    monkeypatch.setattr(icp, "run_kiss_icp_jobs", kiss_icp)
    monkeypatch.setattr("pco.evaluation.metrics.evaluate_trajectory", trajectory)
    run = tmp_path / "run"
    monkeypatch.setattr("pco.training.runs.load_model", lambda r: r == run and calls.__setitem__(
        "models", calls["models"] + 1) or "model")
    run.mkdir()
    (run / "best.pt").write_bytes(b"weights")
    past = os.stat(run / "best.pt").st_mtime - 100
    os.utime(run / "best.pt", (past, past))
    os.utime(scans["10, every scan"].files[0], (past, past))
    return cfg, run, calls


def test_the_prior_study_puts_each_odometry_in_its_own_row(prior_study):
    cfg, run, calls = prior_study
    rows, trajectories = learned_prior.study(cfg, run)
    got = {(r["drive"], r["method"]): r for r in rows}
    assert [(r["drive"], r["method"]) for r in rows] == [
        (d, m) for d in ("10, every scan", "10, every 2nd scan") for m in learned_prior.METHODS]
    every, second = "10, every scan", "10, every 2nd scan"
    # where each trajectory ends (x): 5 m + 4 steps; DeepPCO's 10 % long, guided's 1 m long
    assert got[every, "deeppco"]["t_err_pct"] == pytest.approx(5 + 4.4)
    assert got[every, "kiss-icp"]["t_err_pct"] == pytest.approx(9.0)
    assert got[every, "kiss-icp + deeppco"]["t_err_pct"] == pytest.approx(10.0)
    assert got[second, "kiss-icp + deeppco"]["t_err_pct"] == pytest.approx(14.0)
    assert got[second, "kiss-icp two guesses"]["t_err_pct"] == pytest.approx(13.25)
    assert got[second, "kiss-icp"]["r_err_deg_per_100m"] == pytest.approx(113.0)
    assert got[second, "deeppco"]["r_rel_deg"] == pytest.approx(200 + 5 + 4 * 2.2)
    assert got[every, "kiss-icp"]["t_rel_m"] == 5.0 and "ate" not in got[every, "kiss-icp"]
    # failures: DeepPCO's last step turned 1.5 deg > prior.max_r_deg, guided's last 1 m off
    assert [got[every, m]["failures"] for m in learned_prior.METHODS] == [1, 0, 1, 0]
    assert (run / "prior" / "synthetic-tiny-10-skip2.json").is_file()
    assert calls["progress"] == [False, False]  # drives, then KISS-ICP: no bars unless asked
    # frames per second: the guided one pays a DeepPCO pass per frame: 1 / (1/5 + 1/20),
    # and so does the two-guess one: 1 / (1/8 + 1/20); the plain one is its own beside it
    assert [got[every, m]["fps"] for m in learned_prior.METHODS] == [
        20.0, 10.0, 4.0, pytest.approx(1 / (1 / 8 + 1 / 20))]
    assert got[every, "kiss-icp"]["m/frame"] == 1.0 and got[second, "kiss-icp"]["m/frame"] == 2.0
    assert got[second, "deeppco"]["skip"] == 2 and got[every, "deeppco"]["frames"] == 5
    # the jobs: guided from DeepPCO's motions, then the two-guess run with the plain one
    # beside it (none kept yet), every skip-th frame
    (jobs,) = calls["jobs"]
    assert [("two_guess" in j, j.get("beside")) for j in jobs] == [(False, None), (True, True)] * 2
    assert jobs[1]["two_guess"] == learned_prior.two_guess(cfg)
    assert [j["frames"] for j in jobs] == [slice(0, 5)] * 2 + [slice(None, None, 2)] * 2
    # every scan from its own guess: the evaluation's run of drive 10, kept and reused
    from pco.evaluation.icp import poses_path

    assert [j["keep"] for j in jobs] == [None, poses_path(cfg, "10", 5), None, None]
    np.testing.assert_allclose(jobs[3]["guesses"][:, :3, 3], _steps(4, 2.2)[:, :3, 3])
    kept = learned_prior.learned_kept(run, learned_prior.drives(cfg, False))
    assert kept[second] == {"tried": 2, "kept": 1, "frames": 5}
    t = trajectories[every]
    assert list(t) == ["ground truth", *learned_prior.METHODS]
    np.testing.assert_allclose(t["kiss-icp"], t["ground truth"], atol=1e-12)
    assert t["kiss-icp + deeppco"][-1, 0, 3] == pytest.approx(10.0)


def test_the_prior_study_reuses_its_results_until_the_weights_change(prior_study):
    cfg, run, calls = prior_study
    first = learned_prior.study(cfg, run, progress=True)[0]
    assert calls["progress"] == [True, True]
    # a result written in the same instant as the weights is fresh
    weights = os.stat(run / "best.pt").st_mtime
    for f in (run / "prior").iterdir():
        os.utime(f, (weights, weights))
    assert learned_prior.study(cfg, run)[0] == first
    assert len(calls["jobs"]) == 1 and calls["models"] == 1  # nothing computed again
    future = os.stat(run / "best.pt").st_mtime + 1000
    os.utime(run / "best.pt", (future, future))  # newer weights: every drive again
    learned_prior.study(cfg, run)
    assert len(calls["jobs"]) == 2 and len(calls["jobs"][1]) == 4 and calls["models"] == 2
    scans = learned_prior.drives(cfg, False)[0].scans().files[0]
    later = os.stat(run / "best.pt").st_mtime + 1000
    os.utime(scans, (later, later))  # newer scans: every drive again (they share the file)
    learned_prior.study(cfg, run)
    assert len(calls["jobs"]) == 3
    # other two-guess settings: that run alone, on every drive, the rest read back
    for f in (run / "prior").iterdir():
        os.utime(f, (later, later))
    cfg.prior.margin = 0.1
    again = learned_prior.study(cfg, run)[0]
    assert [("two_guess" in j, j.get("beside"), j["keep"]) for j in calls["jobs"][3]] == [
        (True, None, None)] * 2
    assert calls["jobs"][3][0]["two_guess"].margin == 0.1
    kept = [r for r in again if r["method"] != "deeppco"]
    assert kept == [r for r in first if r["method"] != "deeppco"]


#: the fake scores: t_rel of each method (its index + 1) plus the level's rank / 100
RANK = {"clean": 0, "noise-0.1": 1, "noise-0.3": 2, "dropout-0.6": 3}


@pytest.fixture
def robustness_study(tmp_path, monkeypatch):
    from pco.evaluation import experiments
    from pco.evaluation import icp

    monkeypatch.setenv("PCO_HOME", str(tmp_path))
    cfg = load_config("tiny", {"robustness.noise": [0.1, 0.3], "robustness.dropout": [0.6],
                               "robustness.beams": [], "robustness.fog": [],
                               "robustness.motion": [], "robustness.sequences": ["04", "10"]})
    calls = {"icp": [], "nets": []}

    def name(c):
        return "clean" if c is None else c.name

    def kiss_icp(jobs, progress):
        assert progress is False
        calls["icp"] += [(j["sequence"], name(j["corruption"]), j["frames"]) for j in jobs]
        # the clean drive is the evaluation's KISS-ICP run of the same scans (icp.poses_path)
        assert [j["keep"] is not None for j in jobs] == [j["corruption"] is None for j in jobs]
        return [((j["sequence"], name(j["corruption"])), {"frames_per_s": 7.0}) for j in jobs]

    def icp_scores(c, seq, poses, stats):
        assert c is cfg and poses[0] == seq
        return {"t_rel_m": 3 + RANK[poses[1]] / 100 + (seq == "10"), "fps": stats["frames_per_s"]}

    def net_scores(c, model, seq, corruption):
        assert c is cfg
        calls["nets"].append((model, seq, name(corruption)))
        return {"t_rel_m": {"plain": 1, "augmented": 2}[model] + RANK[name(corruption)] / 100
                + (seq == "10")}

    monkeypatch.setattr(icp, "run_kiss_icp_jobs", kiss_icp)
    monkeypatch.setattr(robustness, "icp_metrics", icp_scores)
    monkeypatch.setattr(robustness, "network_metrics", net_scores)
    monkeypatch.setattr(robustness, "frame_count",
                        lambda c, seq: {"04": 6, "10": 8}[seq] if c is cfg else None)
    monkeypatch.setattr(experiments, "data_mtime",
                        lambda c, seqs: 1000.0 if c is cfg and seqs in (["04"], ["10"]) else None)
    monkeypatch.setattr("pco.training.runs.load_model", lambda run: Path(run).name)
    runs = {}
    for method, folder in (("deeppco", "plain"), ("deeppco augmented", "augmented")):
        runs[method] = tmp_path / folder
        runs[method].mkdir()
        (runs[method] / "best.pt").write_bytes(b"weights")
    return cfg, runs, calls


def test_the_robustness_study_gives_every_method_its_own_score_at_every_level(robustness_study):
    cfg, runs, calls = robustness_study
    rows = robustness.study(cfg, runs)
    t = {(r["kind"], r["level"], r["method"], r["sequence"]): r["t_rel_m"] for r in rows}
    # the clean drive starts the curve of every kind studied (at that kind's clean level)
    for kind, clean in robustness.CLEAN.items():
        assert t[kind, clean, "kiss-icp", "04"] == 3.0
    assert t["noise", 0.1, "deeppco", "04"] == pytest.approx(1.01)
    assert t["noise", 0.3, "deeppco augmented", "04"] == pytest.approx(2.02)
    assert t["dropout", 0.6, "kiss-icp", "10"] == pytest.approx(4.03)
    assert t["noise", 0.0, "deeppco augmented", "10"] == 3.0  # 2 + drive 10's 1
    # 2 drives x (5 clean rows + 3 corrupted) x 3 methods
    assert len(rows) == len(t) == 2 * 8 * 3
    first = rows[0]
    assert (first["unit"], first["frames"], first["sequence"]) == ("m", 6, "04")
    assert {r["frames"] for r in rows if r["sequence"] == "10"} == {8}
    assert {r["unit"] for r in rows if r["kind"] == "dropout"} == {"fraction lost"}
    assert [r["method"] for r in rows[:3]] == list(robustness.METHODS)
    assert calls["icp"] == [(s, c, slice(0, n)) for s, n in (("04", 6), ("10", 8))
                            for c in ("clean", "noise-0.1", "noise-0.3", "dropout-0.6")]
    assert sorted(calls["nets"]) == sorted((m, s, c) for m in ("plain", "augmented")
                                           for s in ("04", "10") for c in RANK)
    home = cfg.runs_dir.parent
    assert sorted(p.relative_to(home).as_posix() for p in home.rglob("*.json")) == sorted(
        [f"runs/kiss-icp/robustness/synthetic-tiny-{s}-{n}-{c}.json"
         for s, n in (("04", 6), ("10", 8)) for c in RANK]
        + [f"{run}/robustness/{s}-{n}-{c}.json" for run in ("plain", "augmented")
           for s, n in (("04", 6), ("10", 8)) for c in RANK])


def test_a_new_level_computes_only_that_level(robustness_study, monkeypatch):
    cfg, runs, calls = robustness_study
    robustness.study(cfg, runs)
    calls["icp"].clear(), calls["nets"].clear()
    for f in cfg.runs_dir.parent.rglob("*.json"):  # written in the same instant: still fresh
        os.utime(f, (1000.0, 1000.0))
    for run in runs.values():
        os.utime(run / "best.pt", (1000.0, 1000.0))
    assert robustness.study(cfg, runs) and calls == {"icp": [], "nets": []}  # all reused
    monkeypatch.setitem(RANK, "dropout-0.9", 4)
    cfg.robustness.dropout = [0.6, 0.9]
    rows = robustness.study(cfg, runs)
    assert calls["icp"] == [("04", "dropout-0.9", slice(0, 6)), ("10", "dropout-0.9", slice(0, 8))]
    assert sorted(calls["nets"]) == [("augmented", "04", "dropout-0.9"),
                                     ("augmented", "10", "dropout-0.9"),
                                     ("plain", "04", "dropout-0.9"), ("plain", "10", "dropout-0.9")]
    assert sorted(r["t_rel_m"] for r in rows if r["level"] == 0.9 and r["method"] == "deeppco"
                  ) == pytest.approx([1.04, 2.04])
    future = time.time() + 1000
    os.utime(runs["deeppco"] / "best.pt", (future, future))  # one run retrained: only its scores
    calls["nets"].clear()
    robustness.study(cfg, runs)
    assert {m for m, _, _ in calls["nets"]} == {"plain"} and len(calls["nets"]) == 2 * 5


def test_the_prior_drives_are_the_skip_sweep_then_the_scenarios(tmp_path, monkeypatch):
    monkeypatch.setenv("PCO_HOME", str(tmp_path))
    simulated = []
    monkeypatch.setattr("pco.data.synthetic.simulate_scenarios",
                        lambda roots, seq, **kw: simulated.append((roots, seq, kw)))
    cfg = load_config("tiny", {"prior.skips": [1, 2, 3], "prior.scenarios": ["braking", "turns"]})
    assert learned_prior.drives(cfg, progress=True) and simulated[-1][2]["progress"] is True
    simulated.clear()
    every = learned_prior.drives(cfg)
    assert simulated[0][2]["progress"] is False
    assert [(d.name, d.sequence, d.skip) for d in every] == [
        ("10, every scan", "10", 1), ("10, every 2nd scan", "10", 2), ("10, every 3rd scan", "10", 3),
        ("braking", "10", 1), ("turns", "10", 1)]
    assert every[0].cfg is cfg and every[3].cfg.data_root == tmp_path / "data" / "braking-tiny"
    assert every[4].cfg.data.kitti_root is None and cfg.data_root == tmp_path / "data" / "synthetic-tiny"
    # both scenario drives in one batch (generated side by side), each under its own root
    assert len(simulated) == 1
    roots, seq, kw = simulated[0]
    assert roots == {"braking": tmp_path / "data" / "braking-tiny",
                     "turns": tmp_path / "data" / "turns-tiny"} and seq == "10"
    assert (kw["frames"], kw["seed"], kw["sensor"]) == (30, 0, cfg.sensor)
    assert every[1].key == "synthetic-tiny-10-skip2" and every[4].key == "turns-tiny-10-skip1"
    from pco.evaluation.icp import poses_path

    motions = np.zeros((9, 4, 4))  # 10 scans: every 3rd of 30
    base = {"root": str(cfg.data_root), "sequence": "10", "frames": slice(None, None, 3),
            "voxel_size": cfg.eval.icp_voxel_size, "max_range": cfg.eval.icp_max_range}
    two = learned_prior.two_guess(cfg)
    assert (two.fit, two.trigger, two.margin) == (
        cfg.prior.fit, cfg.prior.trigger, cfg.prior.margin)
    # the plain run, not kept, runs beside the two-guess one
    assert learned_prior.icp_jobs(cfg, every[2], motions) == {
        "kiss-icp + deeppco": {**base, "guesses": motions, "keep": None},
        "kiss-icp two guesses": {**base, "guesses": motions, "two_guess": two, "keep": None,
                                 "beside": True}}
    assert learned_prior.icp_jobs(cfg, every[2], motions, {"kiss-icp", "kiss-icp + deeppco"}) == {
        "kiss-icp": {**base, "keep": None},
        "kiss-icp + deeppco": {**base, "guesses": motions, "keep": None}}
    # every scan from its own guess is kept where the evaluation keeps its run of those scans,
    # by the two-guess job that runs it beside itself
    jobs = learned_prior.icp_jobs(cfg, every[0], np.zeros((29, 4, 4)))
    assert list(jobs) == ["kiss-icp + deeppco", "kiss-icp two guesses"]
    both = jobs["kiss-icp two guesses"]
    assert (both["frames"], both["keep"], both["beside"]) == (
        slice(0, 30), poses_path(cfg, "10", 30), True)
    assert jobs["kiss-icp + deeppco"]["keep"] is None
    # once kept, it is read back and the two-guess run goes alone
    monkeypatch.setattr("pco.evaluation.icp.kept_run", lambda job: (np.eye(4)[None], {}))
    jobs = learned_prior.icp_jobs(cfg, every[0], np.zeros((29, 4, 4)))
    assert jobs["kiss-icp"]["keep"] == poses_path(cfg, "10", 30)
    alone = jobs["kiss-icp two guesses"]
    assert alone["keep"] is None and "beside" not in alone
    scenario = learned_prior.icp_jobs(cfg, every[3], np.zeros((29, 4, 4)))["kiss-icp"]
    assert scenario["keep"] == poses_path(every[3].cfg, "10", 30) != jobs["kiss-icp"]["keep"]
    assert scenario["root"] == str(tmp_path / "data" / "braking-tiny")
    assert [learned_prior.ordinal(k) for k in (1, 12, 13, 22, 23, 101, 111, 112)] == [
        "1st", "12th", "13th", "22nd", "23rd", "101st", "111th", "112th"]


def test_the_robustness_levels_frames_and_jobs(tmp_path, monkeypatch):
    from pco.data.corruptions import Corruption

    class Drive:
        def __init__(self, root, sequence, frames=None):
            self.n = {"04": 40, "10": 12}[sequence]

        def __len__(self):
            return self.n

    monkeypatch.setattr(robustness, "KittiOdometry", Drive)
    cfg = load_config("tiny", {"robustness.icp_frames": 20})
    assert robustness.levels(cfg) == [
        Corruption("noise", 0.1), Corruption("noise", 0.3), Corruption("dropout", 0.6),
        Corruption("dropout", 0.9), Corruption("beams", 16), Corruption("fog", 30.0),
        Corruption("motion", 1)]
    # the first icp_frames of each drive, or all of a shorter one; 0: all
    assert (robustness.frame_count(cfg, "04"), robustness.frame_count(cfg, "10")) == (20, 12)
    cfg.robustness.icp_frames = 0
    assert robustness.frame_count(cfg, "04") == 40
    job = robustness.icp_job(cfg, "04", Corruption("fog", 30.0))
    assert job == {"root": str(cfg.data_root), "sequence": "04", "frames": slice(0, 40),
                   "corruption": Corruption("fog", 30.0), "sensor": cfg.sensor,
                   "voxel_size": cfg.eval.icp_voxel_size, "max_range": cfg.eval.icp_max_range,
                   "keep": None}
    # the clean drive's run is the evaluation's of the same scans
    from pco.evaluation.icp import poses_path

    assert robustness.icp_job(cfg, "04", None)["keep"] == poses_path(cfg, "04", 40)


def test_deeppco_is_scored_on_the_frames_kiss_icp_scores(monkeypatch):
    from pco.data.corruptions import Corruption

    class Drive:
        def __init__(self, root, sequence, frames=None):
            assert (root, sequence) == (cfg.data_root, "04")
            self.poses, self.Tr = np.arange(40), "Tr"

        def __len__(self):
            return 40

    seen = {}

    def predict(model, c, name, sequence, corruption=None):
        assert c is cfg
        seen["predict"] = (model, name, sequence, corruption)
        return np.arange(39)

    def evaluate(poses, pred, Tr=None, lengths=None):
        seen["evaluate"] = (poses, pred, Tr, lengths)
        return {"t_rel_m": 1, "r_rel_deg": 2, "t_err_pct": 3, "r_err_deg_per_100m": 4, "other": 5}

    cfg = load_config("tiny", {"robustness.icp_frames": 10})
    monkeypatch.setattr(robustness, "KittiOdometry", Drive)
    monkeypatch.setattr("pco.evaluation.experiments.predict_sequence", predict)
    monkeypatch.setattr("pco.evaluation.metrics.evaluate_predictions", evaluate)
    c = Corruption("noise", 0.1)
    assert robustness.network_metrics(cfg, "model", "04", c) == {
        "t_rel_m": 1.0, "r_rel_deg": 2.0, "t_err_pct": 3.0, "r_err_deg_per_100m": 4.0}
    assert seen["predict"] == ("model", "deeppco", "04", c)
    poses, pred, Tr, lengths = seen["evaluate"]
    assert list(poses) == list(range(10)) and list(pred) == list(range(9))  # 10 scans, 9 pairs
    assert (Tr, lengths) == ("Tr", cfg.eval.segment_lengths)


def test_growth_is_each_level_over_the_clean_one_mean_or_per_drive():
    from helpers import robustness_rows

    rows = (robustness_rows("beams", {"a": {64: 0.1, 32: 0.2, 16: 0.4}}, "04")
            + robustness_rows("beams", {"a": {64: 0.3, 32: 0.3, 16: 0.5}}, "10"))
    assert robustness.ordered_levels(rows, "beams") == [64, 32, 16]  # fewer beams: stronger
    assert robustness.growth(rows, "beams", "a", "04") == pytest.approx({64: 1.0, 32: 2.0, 16: 4.0})
    # the mean over the drives: 0.2, 0.25, 0.45
    assert robustness.growth(rows, "beams", "a") == pytest.approx({64: 1.0, 32: 1.25, 16: 2.25})
    assert robustness.breaking_level(rows, "beams") == {"a": 16}
    assert robustness.breaking_level(rows, "beams", factor=1.2) == {"a": 32}
    assert robustness.breaking_level(rows, "beams", sequence="04", factor=2.0) == {"a": 32}
    # on r_rel (0.1, 0.15, 0.3 on 04) it breaks later than on t_rel
    turned = [{**r, "r_rel_deg": {64: 0.1, 32: 0.15, 16: 0.3}[r["level"]]} for r in rows]
    assert robustness.breaking_level(turned, "beams", sequence="04", metric="r_rel_deg") == {
        "a": 16}
    noise = robustness_rows("noise", {"a": {0.0: 0.1, 0.3: 0.3, 0.1: 0.15}})
    assert robustness.ordered_levels(noise, "noise") == [0.0, 0.1, 0.3]


def test_deeppcos_motions_are_its_predictions_as_poses_at_its_rate(monkeypatch):
    built, asked = [], []
    pred = np.array([[1.0, 0, 0, 0, 0, 0.1]] * 6)
    cfg = load_config("tiny")
    monkeypatch.setattr("pco.training.dataset.build_cache",
                        lambda c, enc, seqs: built.append((c is cfg, enc, seqs)))
    monkeypatch.setattr("pco.evaluation.experiments.predict_sequence",
                        lambda model, c, name, seq, skip=1: asked.append(
                            (model, c is cfg, name, seq, skip)) or pred)
    clock = iter([10.0, 12.0])
    monkeypatch.setattr(learned_prior.time, "perf_counter", lambda: next(clock))
    motions, fps = learned_prior.deeppco_motions("model", learned_prior.Drive("d", cfg, "10", 3))
    assert built == [(True, "panoramic", ["10"])] and asked == [("model", True, "deeppco", "10", 3)]
    np.testing.assert_allclose(motions, from_6dof(pred))
    assert fps == 3.0  # 6 pairs in 2 s


def test_kiss_icps_scores_are_on_the_studys_frames(monkeypatch):
    opened = {}

    class Drive:
        def __init__(self, root, sequence, frames=None):
            assert root == cfg.data_root
            opened[sequence] = frames
            self.n = {"04": 50, "10": 20}[sequence]

        def __len__(self):
            return self.n

    def evaluate(kitti, poses, lengths):
        assert isinstance(kitti, Drive) and poses == "poses"
        assert lengths == cfg.eval.segment_lengths
        return {"t_rel_m": 0.5, "r_rel_deg": 0.25, "t_err_pct": 2, "r_err_deg_per_100m": 1,
                "ate": 9}

    cfg = load_config("tiny", {"robustness.icp_frames": 30})
    monkeypatch.setattr(robustness, "KittiOdometry", Drive)
    monkeypatch.setattr("pco.evaluation.icp.evaluate_icp", evaluate)
    scores = robustness.icp_metrics(cfg, "04", "poses", {"frames_per_s": 12.5})
    assert scores == {"t_rel_m": 0.5, "r_rel_deg": 0.25, "t_err_pct": 2.0,
                      "r_err_deg_per_100m": 1.0, "fps": 12.5}
    assert opened["04"] == slice(0, 30)
    robustness.icp_metrics(cfg, "10", "poses", {"frames_per_s": 12.5})
    assert opened["10"] == slice(0, 20)  # a drive shorter than icp_frames: all its scans


def test_a_drive_reads_every_skip_th_scan(monkeypatch):
    monkeypatch.setattr(learned_prior, "KittiOdometry", lambda root, seq, frames: (root, seq, frames))
    cfg = load_config("tiny")
    assert learned_prior.Drive("d", cfg, "10", 3).scans() == (cfg.data_root, "10", slice(None, None, 3))
