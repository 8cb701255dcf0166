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
