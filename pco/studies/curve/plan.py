"""The curve's first screen: what it trains, reuses and simulates, its time and disk,
before anything is written (as ``pco.report.plan`` does for a reproduction)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from pco.config.profile import Config, for_model, relative_path, work_root
from pco.studies.curve.design import (MODEL, CurveError, curve_config, curve_drives, finished,
                                      schedule, scored_drives)


@dataclass
class CurvePlan:
    """Every run of the curve with its cost, and the data still to be made."""

    cfg: Config
    device: str
    runs: list[dict] = field(default_factory=list)  # pairs, seed, epochs, steps, status
    samples_per_s: float = 0.0  # the trainer's step timed here, in its precision
    scans: int = 0  # still to simulate
    data_bytes: int = 0
    free: int = 0

    def run_seconds(self, run: dict) -> float:
        """One run's training time at the timed speed: its samples over samples/s."""
        batch = for_model(self.cfg, MODEL).train.batch_size
        return run["epochs"] * run["steps"] * batch / max(self.samples_per_s, 1e-9)

    @property
    def seconds(self) -> float:
        return sum(self.run_seconds(r) for r in self.runs if r["status"] == "train")

    def check_disk(self) -> None:
        """CurveError when the data to write exceed the free space."""
        if self.data_bytes > self.free:
            raise CurveError(f"not enough disk at {relative_path(work_root())}: the curve "
                             f"writes about {self.data_bytes / 2**30:.1f} GB, "
                             f"{self.free / 2**30:.1f} GB is free")

    def needs_asking(self) -> bool:
        return bool(self.questions())

    def questions(self) -> list[str]:
        from pco.report.plan import ASK_BYTES, ASK_SECONDS

        if self.seconds > ASK_SECONDS or self.data_bytes > ASK_BYTES:
            return [f"the curve takes about {self.seconds / 3600:.1f} h and writes "
                    f"{self.data_bytes / 2**30:.1f} GB"]
        return []

    def first_screen(self) -> str:
        cfg, c = self.cfg, self.cfg.curve
        drives = curve_drives(cfg)
        lines = [f"pco curve: profile '{cfg.name}', DeepPCO on {', '.join(map(str, c.pairs))} "
                 f"distinct pairs from drives {', '.join(drives)}, scored on "
                 f"{', '.join(scored_drives(cfg) + cfg.unseen)} (whole, held out from every "
                 "run)",
                 f"device: {self.device}: {self.samples_per_s:.0f} samples/s",
                 f"data: {self.scans} scans to simulate ({self.data_bytes / 2**30:.1f} GB with "
                 f"their encoded cache), {self.free / 2**30:.1f} GB free",
                 "", f"{'pairs':>7}{'seed':>5}{'epochs':>7}{'steps':>7}{'min':>6}  status"]
        for r in self.runs:
            lines.append(f"{r['pairs']:>7}{r['seed']:>5}{r['epochs']:>7}{r['epochs'] * r['steps']:>7}"
                         f"{self.run_seconds(r) / 60:>6.1f}  {r['status']}")
        todo = sum(r["status"] == "train" for r in self.runs)
        lines += ["", f"time: about {self.seconds / 60:.0f} min for the {todo} of "
                  f"{len(self.runs)} runs not finished yet (timed here; data and scoring on top)"]
        return "\n".join(lines)


def plan_curve(cfg: Config, device, device_name: str | None = None) -> CurvePlan:
    """The curve's first screen: what it trains, reuses and simulates; writes nothing."""
    from pco.report.plan import POINT_BYTES, RETURN_FRACTION, _encoded_bytes, free_space
    from pco.training.costs import time_model

    ccfg = curve_config(cfg)
    runs = []
    for n in cfg.curve.pairs:
        epochs, steps, _ = schedule(cfg, n)
        for seed in cfg.curve.seeds:
            runs.append({"pairs": n, "seed": seed, "epochs": epochs, "steps": steps,
                         "status": "reuse" if finished(cfg, n, seed) else "train"})
    scans = 0
    if not cfg.uses_real_kitti:  # the profile's own drives: those its reproduction made are kept
        from pco.data.synthetic import MANIFEST

        drives = dict.fromkeys([*ccfg.data.sequences, *scored_drives(cfg), *cfg.unseen])
        scans = sum(cfg.data.frames for seq in drives
                    if not (Path(cfg.data_root) / "sequences" / seq / MANIFEST).is_file())
    s = cfg.sensor
    scan = s.beams * s.azimuth_steps * RETURN_FRACTION * POINT_BYTES
    data = scans * (scan + _encoded_bytes(cfg, "panoramic") + 128)
    rate, _, _ = time_model(ccfg, MODEL, device)  # the precision is in the device line
    return CurvePlan(cfg, device_name or str(device), runs, rate, scans, int(data),
                     free_space(work_root())[0])
