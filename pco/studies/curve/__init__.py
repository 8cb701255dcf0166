"""How much data DeepPCO needs: a learning curve scored on whole held-out drives.

The paper trains on ~21,700 pairs (KITTI 00-08 and 09 less the test drives); a laptop
profile trains on well under a tenth of that. The curve trains DeepPCO at the profile's sizes and recipe on
``curve.pairs`` distinct training pairs (2-3 seeds each) and scores every run on whole
training drives held out from all of them (``curve.held_out``, never the test drives):

- the pairs of a point are the first ``n / D`` pairs of each of the ``D`` curve drives
  (``curve.train``), followed by that stretch's validation tail (``train.val_fraction`` of
  it, as the profile's own runs have): a larger point drives further along every street;
- every run takes the same ``curve.steps`` optimizer steps (a small set is seen for more
  epochs, the learning-rate halving at the profile's fraction of them), so the x axis
  changes the distinct data and nothing else: with equal epochs instead, the small sets
  would also get a fraction of the training;
- scored (t_rel, Table I's pooled RMSE) on the held-out drives: DeepPCO's output (Eq. 5),
  each sub-network's own translation, and the mean-motion predictor of the run's own
  training pairs; and on the run's validation tail, to show what the tails miss.

    plan = plan_curve(cfg, device)               # the first screen: time, disk; writes nothing
    rows = run_curve(cfg)                        # reuses the finished runs
    write_curve(cfg, rows, folder, command, wall_s)

The drives are the profile's synthetic world driven further (``curve_frames``) under
``data/synthetic-<profile>-curve`` (real KITTI: prefixes of its training drives); the
held-out drives are the profile's own, as its reproduction makes them.
"""

from __future__ import annotations

from pco.studies.curve.design import (MODEL, PAPER_PAIRS, SCORES, TARGET_GAIN, CurveError,
                                      curve_config, curve_drives, curve_frames, finished, identity,
                                      per_drive, report_folder, run_folder, same_identity,
                                      schedule, scoring_config, split_for, tail_of)
from pco.studies.curve.findings import (LABELS, curve_rows, display_table, power_law, read_curve,
                                summarise, verdict, write_curve)
from pco.studies.curve.plan import CurvePlan, plan_curve
from pco.studies.curve.runs import run_curve, run_point

__all__ = [
    "MODEL", "PAPER_PAIRS", "SCORES", "TARGET_GAIN", "CurveError", "curve_config",
    "curve_drives", "curve_frames", "finished", "identity", "per_drive", "report_folder",
    "run_folder", "same_identity", "schedule", "scoring_config", "split_for", "tail_of", "LABELS",
    "curve_rows", "display_table", "power_law", "read_curve", "summarise", "verdict",
    "write_curve", "CurvePlan", "plan_curve", "run_curve", "run_point",
]
