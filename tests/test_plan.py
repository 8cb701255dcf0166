"""The first screen and its questions on a plan of known sizes: minutes, hours, bytes."""

from __future__ import annotations

import json

import pytest

from pco.config.profile import load_config
from pco.models import FROM_SCRATCH
from pco.report.plan import ASK_BYTES, ASK_SECONDS, Plan, PlanError, Training

GB = 2**30


def _plan(trainings, disk=None, cfg=None, free=100 * GB, headroom=0):
    return Plan(cfg or load_config("tiny"), "CPU (2 cores)", trainings,
                disk if disk is not None else {"data": 3 * 2**20, "runs": 512 * 2**10},
                headroom, free)


def _training(model="deeppco", seed=0, epochs=10, samples=360, status="train", rate=2.0,
              flownet=None):
    return Training(model, seed, epochs, samples, status, "float32", rate, 1000, flownet)


def test_a_training_takes_its_samples_times_epochs_at_its_rate():
    assert _training().seconds == 1800.0  # 360 samples x 10 epochs / 2 per second
    assert _training(status="resume").seconds == 1800.0
    assert _training(status="reuse").seconds == 0.0
    assert _training(rate=None).seconds == 0.0  # not timed: no estimate
    plan = _plan([_training(), _training(seed=1, samples=120, rate=4.0), _training(status="reuse")])
    assert plan.seconds == 1800.0 + 300.0
    assert plan.bytes == 3 * 2**20 + 512 * 2**10


def test_the_first_screen_gives_each_training_and_the_total_in_minutes():
    plan = _plan([_training(), _training("two_stream", 1, 2, 120, "reuse", 4.0),
                  _training("pointnet", 0, 3, 200, "resume", 1.0, FROM_SCRATCH)])
    lines = plan.first_screen().splitlines()
    assert lines[1] == "device: CPU (2 cores)"
    assert lines[2] == "disk: 3.5 MB to write (data 3.0 MB, runs 512.0 kB), 100.0 GB free at " \
        f"{plan.where}"
    row = {line.split()[0]: line.split() for line in lines if line[:1].isalpha()}
    # 360 x 10 / 2 = 1800 s = 30.0 min; reused: 0; 200 x 3 / 1 = 600 s = 10.0 min
    assert row["deeppco"] == ["deeppco", "0", "10", "360", "float32", "2", "30.0", "-", "train"]
    assert row["two_stream"][-3:] == ["0.0", "-", "reuse"]
    assert row["pointnet"][-3:] == ["10.0", "scratch", "resume"]
    assert "time: about 40 min for the 2 of 3 trainings not finished yet (timed here)" in lines
    assert not any("in all" in line for line in lines)  # no other step estimated
    plan.other = {"data": 90.0, "KISS-ICP": 510.0}
    assert plan.total_seconds == 2400.0 + 600.0
    after = plan.first_screen().splitlines()
    assert after[after.index(lines[-2]) + 1] == (
        "      about 50 min in all, with data 1.5, KISS-ICP 8.5 min (at a 2-core CPU's rates)")
    assert f"{FROM_SCRATCH}: pointnet 0" in lines


def test_a_long_or_large_run_asks_and_a_short_small_one_does_not():
    short = _plan([_training(samples=ASK_SECONDS * 2 // 10)])  # exactly an hour: no question
    assert short.seconds == ASK_SECONDS and not short.needs_asking() and short.questions() == []
    long = _plan([_training(samples=540)])  # 540 x 10 / 2 = 2700 s, twice: 1.5 h
    long.trainings.append(_training(seed=1, samples=540))
    assert long.seconds == 5400.0 and long.needs_asking()
    assert long.questions() == ["this run takes about 1.5 h and writes 0.0 GB"]
    hours = _plan([Training("deeppco", 0, 1, 5221, "train", "float32", 1.0)])
    assert hours.questions() == ["this run takes about 1.5 h and writes 0.0 GB"]  # 1.4503 h
    large = _plan([_training()], {"caches": 6 * GB})
    assert large.needs_asking() and large.questions() == [
        "this run takes about 0.5 h and writes 6.0 GB"]
    assert not _plan([_training()], {"caches": ASK_BYTES}).needs_asking()


def test_a_short_training_with_long_other_steps_asks_on_the_whole_time():
    """The question counts the whole reproduction (total_seconds), not the trainings alone."""
    plan = _plan([_training()])  # 1800 s of training: half an hour, no question alone
    assert plan.questions() == []
    plan.other = {"data": 900.0, "KISS-ICP": 2700.0}  # with the other steps: 1.5 h
    assert plan.seconds == 1800.0 and plan.total_seconds == 5400.0
    assert plan.needs_asking()
    assert plan.questions() == ["this run takes about 1.5 h and writes 0.0 GB"]


def test_training_flownets_from_scratch_asks_only_at_the_papers_width():
    scratch = [_training(flownet=FROM_SCRATCH), _training(seed=1, flownet=FROM_SCRATCH),
               _training(seed=2, flownet=FROM_SCRATCH, status="reuse")]
    paper = _plan(scratch, cfg=load_config("tiny", {"model.width": 1.0}))
    assert paper.questions() == ["2 trainings start FlowNetS from scratch (no --flownet-weights: "
                                 "the paper starts from pretrained FlowNet)"]
    assert "1 training start" in _plan(scratch[:1], cfg=paper.cfg).questions()[0]
    assert not _plan(scratch).needs_asking()  # tiny's width 0.25: pretrained weights cannot fit


def test_the_disk_check_counts_the_headroom_of_a_running_training():
    plan = _plan([_training()], {"runs": 6 * GB, "data": GB // 2}, free=7 * GB, headroom=GB // 2)
    plan.check_disk()  # exactly what is free: enough
    plan.headroom = GB // 2 + 1
    with pytest.raises(PlanError) as error:
        plan.check_disk()
    assert str(error.value) == (
        f"not enough disk at {plan.where}: this reproduction writes about 7.0 GB (runs 6.0 GB, "
        "data 512.0 MB), 7.0 GB is free. Free some space, or choose a smaller profile "
        "(--profile quick or tiny).")


def test_sizes_read_in_the_largest_unit_that_fits():
    from pco.report.plan import _size

    assert [_size(n) for n in (0, 1023, 1024, 1536 * 2**10, 2**30 - 1, 3 * GB)] == \
        ["0 B", "1023 B", "1.0 kB", "1.5 MB", "1024.0 MB", "3.0 GB"]


def test_the_plan_trains_deeppco_per_seed_and_every_other_model_once():
    from pco.report.plan import planned_runs

    runs = planned_runs(load_config("tiny", {"train.seed": 3, "train.seeds": [0, 3]}))
    assert runs == [("deeppco", 3), ("deeppco", 0), ("two_stream", 3), ("resnet18", 3),
                    ("deepvo", 3), ("pointnet", 3), ("pointgrid", 3),
                    ("deeppco_single_branch", 0), ("deeppco_single_branch", 3),
                    ("deeppco_augmented", 3)]
    alone = planned_runs(load_config("tiny", {"tables.subnetworks_alone": True}))
    assert alone[:6] == [("deeppco", 0), ("deeppco", 1), ("translation_subnet", 0),
                         ("translation_subnet", 1), ("flownet_subnet", 0), ("flownet_subnet", 1)]
    assert len(alone) == 2 + 4 + 5 + 2 + 1


def test_the_disk_estimate_of_tiny_from_nothing(tmp_path, monkeypatch):
    """Every size by hand: 64 x 1024 rays, 92 % returning, 16 bytes a point; 16x256 uint8
    panoramas, 512 x 3 float32 PointNet inputs, 7 x 16 x 16 x 4 float16 grids; 128 bytes of
    pose per cached scan; 30 scans a drive."""
    from pco.report.plan import RESULTS_BYTES, disk_estimate, scans_to_simulate

    monkeypatch.setenv("PCO_HOME", str(tmp_path))
    cfg = load_config("tiny")
    frames = {"00": 30, "04": 30, "10": 30}
    assert scans_to_simulate(cfg, frames) == 90  # nothing simulated yet
    trainings = [Training("deeppco", 0, 2, 10, "train", parameters=1000),
                 Training("deeppco_augmented", 0, 2, 10, "train", parameters=3000),
                 Training("two_stream", 0, 2, 10, "reuse", parameters=5000)]
    disk, headroom = disk_estimate(cfg, frames, trainings)
    scan = 64 * 1024 * 0.92 * 16
    assert disk["data"] == int((90 + 3 * 30) * scan)  # the drives and the 3 scenario drives
    panorama, pointnet, grid = 30 * (4096 + 128), 30 * (6144 + 128), 30 * (7168 * 2 + 128)
    assert disk["caches"] == (3 * panorama                     # the scenario drives
                              + 3 * (panorama + pointnet + grid)  # every drive, every encoding
                              + 5 * panorama                    # 00 under 5 corruptions (08's model)
                              + 7 * panorama)                   # 10 at 7 levels (08's study)
    assert disk["runs"] == 2 * 4 * (1000 + 3000) and headroom == 2 * 4 * 3000  # not the reused
    assert disk["results"] == RESULTS_BYTES
    # the study on the augmented model's drive: the 4 levels it shares are one cache each
    shared = load_config("tiny", {"robustness.sequences": ["00"]})
    assert disk_estimate(shared, frames, trainings)[0]["caches"] == disk["caches"] - 4 * panorama


def test_the_other_steps_of_tiny_from_nothing_and_what_is_kept(tmp_path, monkeypatch):
    """By hand: 3 drives of 30 scans and 3 scenario drives to simulate; KISS-ICP on the test
    drives 04 and 10, on 10 at 7 levels (clean: the evaluation's run), and on notebook 07's
    drives (10 every 1st, 2nd, 3rd scan: 30 + 15 + 10, the 3 scenarios: 3 x 30) from its own
    guess (10's every scan: the evaluation's run again) and twice from DeepPCO's (the guided
    run and the two-guess one)."""
    from pco.evaluation import experiments
    from pco.evaluation.icp import poses_path
    from pco.report import plan as plan_module
    from pco.studies.learned_prior import drive_keys
    from pco.studies.robustness import icp_path

    monkeypatch.setenv("PCO_HOME", str(tmp_path))
    cfg = load_config("tiny")
    frames = {"00": 30, "04": 30, "10": 30}
    trainings = [Training("deeppco", 0, 2, 10, "train"), Training("deeppco_augmented", 0, 2, 10, "train")]
    assert plan_module.icp_frames(cfg, frames, trainings) == (60 + 7 * 30 + 115, 2 * 145)
    # on 10's first 20 scans the clean run is still the evaluation's (its first 20 poses)
    first = load_config("tiny", {"robustness.icp_frames": 20})
    assert plan_module.icp_frames(first, frames, trainings) == (60 + 7 * 20 + 115, 2 * 145)
    other = plan_module.other_seconds(cfg, frames, trainings)
    # 720 scans to encode: the scenarios, 3 drives x 3 encodings, 00 under 5 corruptions, 10 at 7
    assert other == pytest.approx({"data": 180 / 25.0, "caches": 720 / 160.0,
                                   "KISS-ICP": (385 / 6.0 + 290 / 2.2) / 2, "notebooks": 8 * 15.0 / 2})
    # what is kept is not counted again: 04's poses, 10's fog level, the reused run's skip 2
    for path in (poses_path(cfg, "04", 30), poses_path(cfg, "04", 30).with_suffix(".json"),
                 icp_path(cfg, "10", 30, "fog-30")):
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text("kept")
    run = tmp_path / "runs" / "deeppco-run"
    (run / "prior").mkdir(parents=True)
    (run / "prior" / f"{drive_keys(cfg)[1]}.json").write_text("{}")
    monkeypatch.setattr(experiments, "run_status", lambda c, m, s: (run, True))
    assert plan_module.icp_frames(cfg, frames, trainings) == (385 - 30 - 30, 290)  # training
    reused = [Training("deeppco", 0, 2, 10, "reuse")]
    # the kept skip 2 lacks the two-guess run: that alone runs again on its 15 scans
    assert plan_module.icp_frames(cfg, frames, reused) == (385 - 30 - 30 - 15, 290 - 2 * 15 + 15)
    from dataclasses import asdict

    from pco.studies.learned_prior import TWO_GUESS, two_guess

    (run / "prior" / f"{drive_keys(cfg)[1]}.json").write_text(
        json.dumps({TWO_GUESS: {"settings": asdict(two_guess(cfg))}}))
    assert plan_module.icp_frames(cfg, frames, reused) == (385 - 30 - 30 - 15, 290 - 2 * 15)


def test_a_plan_times_each_model_once_and_reuses_or_resumes_what_exists(tmp_path, monkeypatch):
    from pco.evaluation import experiments
    from pco.report import plan as plan_module

    cfg = load_config("tiny")
    timed = []
    frames = {"00": 30, "04": 30, "10": 30}

    def counted(got, *args):  # a fake's arguments: the plan's config and frames
        assert got is cfg and all(a is frames for a in args)

    def timing(c, model, device):
        assert c is cfg and device == "cpu"
        timed.append(model)
        return 4.0, "bfloat16", 250

    def samples(c, model, f):
        counted(c, f)
        return 100 if model == "deeppco" else 40

    def status(c, model, seed):
        assert c is cfg
        return done.get((model, seed), (None, False))

    def disk(c, f, trainings):
        counted(c, f)
        return {"runs": len(trainings)}, 7

    monkeypatch.setenv("PCO_HOME", str(tmp_path))
    monkeypatch.setattr(plan_module, "frame_counts", lambda c: counted(c) or frames)
    monkeypatch.setattr(plan_module, "scans_to_simulate", lambda c, f: counted(c, f) or 0)
    monkeypatch.setattr(plan_module, "time_model", timing)
    monkeypatch.setattr(plan_module, "training_samples", samples)
    monkeypatch.setattr(plan_module, "disk_estimate", disk)
    monkeypatch.setattr(plan_module, "free_space",
                        lambda path: (7 * GB, tmp_path) if path == tmp_path else None)
    done = {("deeppco", 0): (tmp_path, True), ("deeppco", 1): (tmp_path, False)}
    monkeypatch.setattr(experiments, "run_status", status)
    plan = plan_module.make_plan(cfg, "cpu", "CPU (2 cores)")
    assert plan.cfg is cfg and plan.disk == {"runs": len(plan.trainings)} and plan.headroom == 7
    status = {(t.model, t.seed): t.status for t in plan.trainings}
    assert status[("deeppco", 0)] == "reuse" and status[("deeppco", 1)] == "resume"
    assert {s for k, s in status.items() if k[0] != "deeppco"} == {"train"}
    assert timed == list(dict.fromkeys(m for m, _ in plan_module.planned_runs(cfg)))
    first = plan.trainings[0]
    assert (first.samples, first.epochs, first.precision, first.samples_per_s,
            first.parameters) == (100, 2, "bfloat16", 4.0, 250)
    assert plan.trainings[1].seconds == 100 * 2 / 4.0
    assert (plan.device, plan.free, plan.where, plan.scans_to_simulate) == (
        "CPU (2 cores)", 7 * GB, tmp_path, 0)
    assert plan.frames is frames  # the first screen's scans per sequence
    assert plan.trainings[0].flownet == FROM_SCRATCH and \
        {t.flownet for t in plan.trainings if t.model == "pointnet"} == {None}
    weights = tmp_path / "flownets.pth"
    weights.write_bytes(b"w")
    cfg = load_config("tiny", {"model.width": 1.0, "train.flownet_weights": str(weights)})
    fresh = plan_module.make_plan(cfg, "cpu", fresh=True)
    assert {t.status for t in fresh.trainings} == {"train"} and fresh.device == "cpu"
    assert fresh.trainings[0].flownet.startswith(f"FlowNetS: pretrained from {weights}")
    monkeypatch.setattr(plan_module, "scans_to_simulate", lambda c, f: 5)
    missing = plan_module.make_plan(cfg, "cpu")
    assert {t.status for t in missing.trainings} == {"train"} and missing.scans_to_simulate == 5


def test_free_space_is_read_where_the_folder_will_be(tmp_path):
    from pco.report.plan import free_space

    free, where = free_space(tmp_path / "not" / "yet")
    assert where == tmp_path and free > 0


def test_the_whole_first_screen(tmp_path, monkeypatch):
    weights = tmp_path / "flownets.pth"
    weights.write_bytes(b"w")
    monkeypatch.setenv("PCO_KITTI_ROOT", str(tmp_path / "kitti"))
    cfg = load_config("tiny")
    pretrained = "FlowNetS: pretrained from flownets.pth (sha256 0)"
    plan = Plan(cfg, "CPU", [
        Training("deeppco", 0, 10, 360, "train", "float32", 2.0, 1, FROM_SCRATCH),
        Training("deeppco", 1, 10, 360, "resume", "bfloat16", 2.5, 1, FROM_SCRATCH),
        Training("two_stream", 0, 3, 50, "reuse", "float32", None, 1, None),
        Training("flownet_subnet", 0, 1, 60, "train", "float32", 1.0, 1, pretrained)],
        {"data": 2 * GB, "caches": 3 * 2**20}, 0, 5 * GB, tmp_path, scans_to_simulate=90,
        frames={"00": 4541, "04": 271, "10": 1201})
    assert plan.first_screen() == "\n".join([
        f"pco reproduce: profile 'tiny' on real KITTI at {tmp_path / 'kitti'}",
        "scans: 00 4541, 04 271, 10 1201",
        "device: CPU",
        f"disk: 2.0 GB to write (data 2.0 GB, caches 3.0 MB), 5.0 GB free at {tmp_path}",
        "",
        "training                 seed epochs  samples precision samples/s      min  FlowNetS   status",
        "deeppco                     0     10      360   float32         2     30.0  scratch    train",
        "deeppco                     1     10      360  bfloat16         2     24.0  scratch    resume",
        "two_stream                  0      3       50   float32         -      0.0  -          reuse",
        "flownet_subnet              0      1       60   float32         1      1.0  pretrained train",
        "",
        "time: about 55 min for the 3 of 4 trainings not finished yet (timed here)",
        f"{FROM_SCRATCH}: deeppco 0, deeppco 1",
        f"{pretrained}: flownet_subnet 0",
        "data: 90 scans to simulate first"])
    monkeypatch.delenv("PCO_KITTI_ROOT")
    plan.cfg = load_config("tiny")
    assert plan.first_screen().startswith(
        "pco reproduce: profile 'tiny' on synthetic KITTI (simulated HDL-64E) at ")


def test_only_incomplete_synthetic_drives_are_simulated(tmp_path, monkeypatch):
    from pco.data.synthetic import MANIFEST
    from pco.report.plan import scans_to_simulate

    monkeypatch.setenv("PCO_HOME", str(tmp_path))
    cfg = load_config("tiny")
    for seq in ("00", "04"):
        folder = cfg.data_root / "sequences" / seq
        folder.mkdir(parents=True)
        (folder / MANIFEST).write_text("{}")
    # 00 complete; 04 written but short of its 30 frames; 10 not written
    assert scans_to_simulate(cfg, {"00": 30, "04": 29, "10": 0}) == 60
    assert scans_to_simulate(cfg, {"00": 30, "04": 30, "10": 30}) == 30
    monkeypatch.setenv("PCO_KITTI_ROOT", str(tmp_path))
    assert scans_to_simulate(load_config("tiny"), {"00": 0, "04": 0, "10": 0}) == 0


def test_what_is_on_disk_already_is_not_counted_again(tmp_path, monkeypatch):
    from pco.data.synthetic import MANIFEST
    from pco.report.plan import disk_estimate
    from pco.studies.learned_prior import scenario_root

    monkeypatch.setenv("PCO_HOME", str(tmp_path))
    monkeypatch.setattr("pco.training.dataset.cache_stem",
                        lambda cfg, enc, seq, c=None: (f"{cfg.name}-{seq}-{enc}-{c and c.name}", {}))
    cfg = load_config("tiny")
    frames = {"00": 30, "04": 30, "10": 30}
    for seq in frames:  # every drive simulated
        (cfg.data_root / "sequences" / seq).mkdir(parents=True)
        (cfg.data_root / "sequences" / seq / MANIFEST).write_text("{}")
    (scenario_root(cfg, "turns") / "sequences" / "10" / "velodyne").mkdir(parents=True)
    cfg.cache_dir.mkdir()
    for name in ("tiny-04-pointnet-None", "tiny-10-panoramic-noise-0.1"):
        (cfg.cache_dir / f"{name}.npy").write_bytes(b"")
    reused = [Training("deeppco", 0, 2, 10, "reuse", parameters=1000)]
    disk, headroom = disk_estimate(cfg, frames, reused)
    scan = 64 * 1024 * 0.92 * 16
    panorama, pointnet, grid = 30 * (4096 + 128), 30 * (6144 + 128), 30 * (7168 * 2 + 128)
    assert disk["data"] == int(2 * 30 * scan)  # braking and featureless only
    assert disk["caches"] == (2 * panorama + 3 * (panorama + pointnet + grid) - pointnet
                              + 6 * panorama)  # 7 levels of 10, one cached
    assert disk["runs"] == 0 and headroom == 0  # nothing to train


def test_a_models_recipe_sets_its_epochs_in_the_plan(tmp_path, monkeypatch):
    from pco.report import plan as plan_module

    cfg = load_config("tiny", {"train.epochs": 3, "recipes": {"two_stream": {"epochs": 7}}})
    monkeypatch.setenv("PCO_HOME", str(tmp_path))
    monkeypatch.setattr(plan_module, "frame_counts", lambda c: {"00": 30, "04": 30, "10": 30})
    monkeypatch.setattr(plan_module, "scans_to_simulate", lambda c, f: 90)  # nothing to reuse
    monkeypatch.setattr(plan_module, "time_model", lambda c, model, device: (5.0, "float32", 10))
    monkeypatch.setattr(plan_module, "training_samples", lambda c, model, f: 50)
    monkeypatch.setattr(plan_module, "disk_estimate", lambda c, f, t: ({"runs": 1}, 0))
    plan = plan_module.make_plan(cfg, "cpu")
    epochs = {t.model: t.epochs for t in plan.trainings}
    assert epochs["two_stream"] == 7 and plan.trainings[0].model == "deeppco"
    assert {e for m, e in epochs.items() if m != "two_stream"} == {3}
    two_stream = next(t for t in plan.trainings if t.model == "two_stream")
    assert two_stream.seconds == 50 * 7 / 5.0


def test_the_caches_step_builds_the_corrupted_training_caches_the_first_screen_counts_there(
        tmp_path, monkeypatch):
    """The augmented model's corrupted training drives are encoded in the caches step (where
    ``missing_caches`` counts their time), not in the training step before its run."""
    from types import SimpleNamespace

    from pco.data import ensure_dataset
    from pco.report.pipeline import build_caches
    from pco.report.plan import missing_caches
    from pco.training.costs import frame_counts

    monkeypatch.setenv("PCO_HOME", str(tmp_path))
    cfg = load_config("tiny", {"data.frames": 6})
    ensure_dataset(cfg, progress=False)
    trainings = [SimpleNamespace(model="deeppco_augmented")]

    def corrupted_training():
        return [(e, s, str(c)) for e, s, c, _ in missing_caches(cfg, frame_counts(cfg), trainings)
                if c is not None and s in cfg.data.train]

    assert len(corrupted_training()) == 5  # its five corruptions of drive 00
    build_caches(cfg)  # the clean caches alone
    assert len(corrupted_training()) == 5
    build_caches(cfg, ["deeppco", "deeppco_augmented", "deeppco"])
    assert corrupted_training() == []
