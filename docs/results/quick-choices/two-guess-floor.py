"""The two-guess KISS-ICP's floor, chosen on the held-out training drives 08 and 09.

usage: PCO_HOME=CHECKOUT python two-guess-floor.py RUN_DIR rows.jsonl    (run the study)
       python two-guess-floor.py --table rows.jsonl                      (print the section)
Runs notebook 07's study with 08 or 09 in place of 10 under the profile's two-guess settings
with no floor, keeping, per drive, constant velocity's fit on every scan and whether DeepPCO's
registration was kept there; the table says, per floor, how many of those keeps a floor would
have undone and on how many scans it skips the second ICP (a floor that undoes no keep gives
the same registrations on every scan, so the same failures, at less cost).
"""
import json
import sys
import time
from pathlib import Path

import numpy as np


def run(run_dir, out):
    from pco.config import load_config
    from pco.studies import learned_prior

    with open(out, "a") as f:
        for seq in ("08", "09"):
            cfg = load_config("quick", {"prior.sequences": [seq], "prior.scenario_sequence": seq,
                                        "prior.floor": None})
            t0 = time.perf_counter()
            rows, _ = learned_prior.study(cfg, run_dir, progress=False)
            fits = {d.name: json.loads((Path(run_dir) / "prior" / f"{d.key}.json").read_text())
                    [learned_prior.TWO_GUESS]["fits"] for d in learned_prior.drives(cfg)}
            for r in rows:
                extra = {"fits": fits[r["drive"]]} if r["method"] == learned_prior.TWO_GUESS else {}
                f.write(json.dumps({"seq": seq, **r, **extra}) + "\n")
            print(seq, f"{time.perf_counter() - t0:.0f} s", flush=True)


def table(path):
    rows = [json.loads(line) for line in open(path)]
    cv = {(r["seq"], r["drive"]): r["failures"] for r in rows if r["method"] == "kiss-icp"}
    two = [r for r in rows if r["method"] == "kiss-icp two guesses"]
    print("| drive | failures, constant velocity | failures, two guesses | DeepPCO's kept "
          "| constant velocity's fit where kept |")
    print("|---|---|---|---|---|")
    for r in two:
        kept = [a for a, k in r["fits"] if k]
        print(f"| {r['drive']} | {cv[r['seq'], r['drive']]} | {r['failures']} | {len(kept)} | "
              f"{', '.join(f'{a:.3f}' for a in kept) or '-'} |")
    print("\n| floor | keeps it undoes | scans without the second ICP |\n|---|---|---|")
    n = sum(len(r["fits"]) for r in two)
    for floor in (0.9, 0.925, 0.95, 0.96, 0.97, 0.98):
        own = np.concatenate([[a for a, _ in r["fits"]] for r in two])
        kept = np.concatenate([[k for _, k in r["fits"]] for r in two]).astype(bool)
        print(f"| {floor:g} | {int((kept & (own >= floor)).sum())} | "
              f"{int((own >= floor).sum())} of {n} ({(own >= floor).mean():.0%}) |")


if __name__ == "__main__":
    table(sys.argv[2]) if sys.argv[1] == "--table" else run(sys.argv[1], sys.argv[2])
