"""A DeepPCO training step with each Translation Sub-Network design (``model.translation``).

    python benchmarks/bench_translation.py [--repeats 10]

An Adam step (forward with both heads, backward, update) of DeepPCO at quick's size (a
16x512 pair, width 0.25, batch 32, float32, 2 torch threads) for every design in
``pco.models.deeppco.TRANSLATION_DESIGNS``. Reference measured in the same run: the
``flownets`` design (FlowNetS's ten layers); the designs are timed in turn, step by step,
so that load from other processes hits each alike; medians are printed.
"""

from __future__ import annotations

import argparse
import statistics
import time

import torch

import pco.models as M
from pco.models.deeppco import TRANSLATION_DESIGNS

REFERENCE = "flownets"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=10)
    args = parser.parse_args()
    torch.set_num_threads(2)
    torch.manual_seed(0)
    x = torch.randn(32, 2, 16, 512)
    steps = {}
    for design in TRANSLATION_DESIGNS:
        model = M.build("deeppco", (2, 16, 512), width=0.25, dropout=0.2, translation=design)
        opt = torch.optim.Adam(model.parameters(), 3e-4)

        def step(model=model, opt=opt):
            opt.zero_grad()
            model.head_outputs(x).sum().backward()
            opt.step()

        for _ in range(3):  # warm-up: allocations, kernels chosen
            step()
        steps[design] = step
    ms = {design: [] for design in steps}
    for _ in range(args.repeats):
        for design, step in steps.items():
            t = time.perf_counter()
            step()
            ms[design].append(1000 * (time.perf_counter() - t))
    ref = statistics.median(ms[REFERENCE])
    for design, times in ms.items():
        med = statistics.median(times)
        print(f"{design:17s} {med:7.1f} ms a step  {med / ref:.2f}x {REFERENCE}")


if __name__ == "__main__":
    main()
