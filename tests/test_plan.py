"""The first screen and its questions on a plan of known sizes: minutes, hours, bytes."""

from __future__ import annotations

import pytest

from pco.config import load_config
from pco.models import FROM_SCRATCH
from pco.plan import ASK_BYTES, ASK_SECONDS, Plan, PlanError, Training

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
    assert "time: about 40 min for the 2 of 3 trainings not finished yet" in plan.first_screen()
    assert f"{FROM_SCRATCH}: pointnet 0" in lines


def test_a_long_or_large_run_asks_and_a_short_small_one_does_not():
    short = _plan([_training(samples=ASK_SECONDS * 2 // 10)])  # exactly an hour: no question
    assert short.seconds == ASK_SECONDS and not short.needs_asking() and short.questions() == []
    long = _plan([_training(samples=540)])  # 540 x 10 / 2 = 2700 s, twice: 1.5 h
    long.trainings.append(_training(seed=1, samples=540))
    assert long.seconds == 5400.0 and long.needs_asking()
    assert long.questions() == ["this run takes about 1.5 h and writes 0.0 GB"]
    large = _plan([_training()], {"caches": 6 * GB})
    assert large.needs_asking() and large.questions() == [
        "this run takes about 0.5 h and writes 6.0 GB"]
    assert not _plan([_training()], {"caches": ASK_BYTES}).needs_asking()


def test_training_flownets_from_scratch_asks_only_at_the_papers_width():
    scratch = [_training(flownet=FROM_SCRATCH), _training(seed=1, flownet=FROM_SCRATCH),
               _training(seed=2, flownet=FROM_SCRATCH, status="reuse")]
    paper = _plan(scratch, cfg=load_config("tiny", {"model.width": 1.0}))
    assert paper.questions() == ["2 trainings start FlowNetS from scratch (no --flownet-weights: "
                                 "the paper starts from pretrained FlowNet)"]
    assert "1 training start" in _plan(scratch[:1], cfg=paper.cfg).questions()[0]
    assert not _plan(scratch).needs_asking()  # tiny's width 0.25: pretrained weights cannot fit


def test_the_disk_check_counts_the_headroom_of_a_running_training():
    plan = _plan([_training()], {"runs": 6 * GB}, free=7 * GB, headroom=GB // 2)
    plan.check_disk()
    plan.headroom = GB + 1
    with pytest.raises(PlanError, match=r"writes about 7.0 GB \(runs 6.0 GB\), 7.0 GB is free"):
        plan.check_disk()


def test_sizes_read_in_the_largest_unit_that_fits():
    from pco.plan import _size

    assert [_size(n) for n in (0, 1023, 1024, 1536 * 2**10, 2**30 - 1, 3 * GB)] == \
        ["0 B", "1023 B", "1.0 kB", "1.5 MB", "1024.0 MB", "3.0 GB"]


def test_the_plan_trains_deeppco_per_seed_and_every_other_model_once():
    from pco.plan import planned_runs

    runs = planned_runs(load_config("tiny", {"train.seed": 3, "train.seeds": [0, 3]}))
    assert runs == [("deeppco", 3), ("deeppco", 0), ("two_stream", 3), ("resnet18", 3),
                    ("deepvo", 3), ("pointnet", 3), ("pointgrid", 3),
                    ("deeppco_single_branch", 0), ("deeppco_single_branch", 3),
                    ("deeppco_augmented", 3)]
    alone = planned_runs(load_config("tiny", {"tables.subnetworks_alone": True}))
    assert [r for r in alone if "subnet" in r[0]] == [
        ("translation_subnet", 0), ("translation_subnet", 1), ("flownet_subnet", 0),
        ("flownet_subnet", 1)]


def test_the_disk_estimate_of_tiny_from_nothing(tmp_path, monkeypatch):
    """Every size by hand: 64 x 1024 rays, 92 % returning, 16 bytes a point; 16x256 uint8
    panoramas, 512 x 3 float32 PointNet inputs, 7 x 16 x 16 x 4 float16 grids; 128 bytes of
    pose per cached scan; 30 scans a drive."""
    from pco.plan import RESULTS_BYTES, disk_estimate, scans_to_simulate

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


def test_a_plan_times_each_model_once_and_reuses_or_resumes_what_exists(tmp_path, monkeypatch):
    from pco import experiments
    from pco import plan as plan_module

    cfg = load_config("tiny")
    timed = []
    monkeypatch.setattr(plan_module, "frame_counts", lambda cfg: {"00": 30, "04": 30, "10": 30})
    monkeypatch.setattr(plan_module, "scans_to_simulate", lambda cfg, frames: 0)
    monkeypatch.setattr(plan_module, "time_model",
                        lambda cfg, model, device: timed.append(model) or (4.0, "bfloat16", 250))
    monkeypatch.setattr(plan_module, "training_samples",
                        lambda cfg, model, frames: 100 if model == "deeppco" else 40)
    monkeypatch.setattr(plan_module, "free_space", lambda path: (7 * GB, tmp_path))
    done = {("deeppco", 0): (tmp_path, True), ("deeppco", 1): (tmp_path, False)}
    monkeypatch.setattr(experiments, "run_status",
                        lambda cfg, model, seed: done.get((model, seed), (None, False)))
    plan = plan_module.make_plan(cfg, "cpu", "CPU (2 cores)")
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
    assert plan.trainings[0].flownet == FROM_SCRATCH and \
        {t.flownet for t in plan.trainings if t.model == "pointnet"} == {None}
    fresh = plan_module.make_plan(cfg, "cpu", fresh=True)
    assert {t.status for t in fresh.trainings} == {"train"} and fresh.device == "cpu"
    monkeypatch.setattr(plan_module, "scans_to_simulate", lambda cfg, frames: 5)
    assert {t.status for t in plan_module.make_plan(cfg, "cpu").trainings} == {"train"}


def test_free_space_is_read_where_the_folder_will_be(tmp_path):
    from pco.plan import free_space

    free, where = free_space(tmp_path / "not" / "yet")
    assert where == tmp_path and free > 0
