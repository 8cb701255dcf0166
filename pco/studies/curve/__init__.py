"""How much data DeepPCO needs: a learning curve scored on whole held-out drives.

The paper trains on ~21,700 pairs (KITTI 00-08 and 09 less the test drives); a laptop
profile trains on well under a tenth of that. The curve trains DeepPCO at the profile's sizes and recipe on
``curve.pairs`` distinct training pairs (2-3 seeds each) and scores every run on whole
training drives held out from all of them (``curve.held_out``, never the test drives):

- the pairs of a point are the first ``n / D`` pairs of each of the ``D`` curve drives
  (the profile's own training drives, ``curve.train`` to name others): a larger point
  drives further along every street, and the largest, every pair, is the profile's own
  training set, so that the curve meets the profile's run there;
- each run picks its epoch as the profile's runs do: on the whole ``data.val`` drives, else
  on the stretch's tail (``train.val_fraction``);
- every run takes the same ``curve.steps`` optimizer steps (a small set is seen for more
  epochs, the learning-rate halving at the profile's fraction of them), so the x axis
  changes the distinct data and nothing else: with equal epochs instead, the small sets
  would also get a fraction of the training;
- scored as the report scores a run (``pco.studies.held_out``: the mean over the drives of
  each drive's own t_rel, and the speed bias) on the held-out drives of the training styles
  (``curve.held_out``, else ``data.val`` and ``data.held_out``) and on those of unseen styles
  (``data.unseen``): DeepPCO's output (Eq. 5), each sub-network's own translation, and the
  mean-motion predictor of the run's own training pairs; and on the stretch after its pairs
  (the tail it would hold out), to show what the tails miss.

    plan = plan_curve(cfg, device)               # the first screen: time, disk; writes nothing
    rows = run_curve(cfg)                        # reuses the finished runs
    write_curve(cfg, rows, folder, command, wall_s)

The drives, their scans and caches are the profile's own, as its reproduction makes them
(real KITTI: prefixes of its training drives).
"""

from __future__ import annotations

from pco.studies.curve.design import (MODEL, PAPER_PAIRS, SCORES, TARGET_GAIN, CurveError,
                                      curve_config, curve_drives, finished, identity, per_drive,
                                      report_folder, run_folder, same_identity, schedule,
                                      scored_drives, scoring_config, split_for, tail_of, tails)
from pco.studies.curve.findings import (LABELS, curve_rows, display_table, power_law, read_curve,
                                summarise, verdict, write_curve)
from pco.studies.curve.plan import CurvePlan, plan_curve
from pco.studies.curve.runs import mean_abs_bias, run_curve, run_point, score_run

__all__ = [
    "MODEL", "PAPER_PAIRS", "SCORES", "TARGET_GAIN", "CurveError", "curve_config",
    "curve_drives", "finished", "identity", "per_drive", "report_folder", "run_folder",
    "same_identity", "schedule", "scored_drives", "scoring_config", "split_for", "tail_of",
    "tails", "LABELS", "curve_rows", "display_table", "power_law", "read_curve", "summarise",
    "verdict", "write_curve", "CurvePlan", "plan_curve", "mean_abs_bias", "run_curve",
    "run_point", "score_run",
]
