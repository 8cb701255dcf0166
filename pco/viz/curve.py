"""Figures of the learning curve (notebook 09): t_rel against distinct training pairs, and
the validation tails against the held-out drives."""

from __future__ import annotations

import numpy as np

#: the curve's lines: score column -> (label, style)
CURVE_LINES = {
    "deeppco": ("DeepPCO (Eq. 5)", dict(color="C0", marker="o")),
    "translation_subnet": ("its Translation Sub-Network", dict(color="C1", marker="s", ls="--")),
    "flownet_subnet": ("its FlowNet sub-network", dict(color="C2", marker="^", ls="--")),
    "mean_motion": ("mean-motion predictor", dict(color="0.4", marker="", ls=":")),
    "unseen_deeppco": ("DeepPCO, unseen styles", dict(color="C3", marker="D")),
    "unseen_mean_motion": ("mean motion, unseen styles", dict(color="C3", marker="", ls=":")),
}


def plot_curve(summary, fit: dict | None = None, ax=None, title: str | None = None):
    """t_rel on the held-out drives against the distinct training pairs (log axis): the mean
    over seeds of each line (the unseen styles' where the curve has them), the seeds' spread
    as a band (± std), and the fitted power law over its range when ``fit``
    (``pco.studies.curve.power_law``) is given."""
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(7, 4))
    n = summary.index.to_numpy(float)
    for key, (label, style) in CURVE_LINES.items():
        if f"{key} mean" not in summary:
            continue
        mean, std = summary[f"{key} mean"].to_numpy(), summary[f"{key} std"].to_numpy()
        ax.plot(n, mean, label=label, ms=5, **style)
        if not key.endswith("mean_motion"):
            ax.fill_between(n, mean - std, mean + std, color=style["color"], alpha=0.15, lw=0)
    if fit is not None:
        x = np.geomspace(*fit["range"], 50)
        ax.plot(x, fit["a"] * x ** -fit["b"], color="C0", lw=1, alpha=0.6,
                label=f"fit: t_rel ~ pairs^-{fit['b']:.2f}")
    ax.set(xscale="log", xlabel="distinct training pairs", ylabel="t_rel on held-out drives (m)",
           title=title or "DeepPCO's learning curve")
    ax.set_xticks(n, [f"{v:,.0f}" for v in n])
    ax.minorticks_off()
    ax.legend(fontsize=8, loc="best")
    ax.figure.tight_layout()
    return ax.figure


def plot_tails(rows, ax=None, title: str | None = None):
    """Each run's error on its validation tail against its error on the held-out drives,
    both over the mean-motion predictor's (1 = no better than a constant guess), on log
    axes: a point above the diagonal is a run the tails flatter."""
    import matplotlib.pyplot as plt
    from matplotlib.ticker import FixedLocator, FuncFormatter, NullFormatter

    if ax is None:
        _, ax = plt.subplots(figsize=(4.8, 4.5))
    rows = [r for r in rows if np.isfinite(r.get("tail_deeppco", np.nan))]
    tail = np.array([r["tail_deeppco"] / r["tail_mean_motion"] for r in rows])
    held = np.array([r["deeppco"] / r["mean_motion"] for r in rows])
    sizes = np.array([r["pairs"] for r in rows], dtype=float)
    dots = ax.scatter(tail, held, c=np.log2(sizes), cmap="viridis", s=30)
    values = np.array([*tail, *held, 1.0])
    lo, hi = values.min() / 1.3, values.max() * 1.3  # log axes: ratios from 0.1 to 10 and more
    ax.plot([lo, hi], [lo, hi], color="0.5", lw=1, ls="--", label="tail = held-out")
    ax.axhline(1.0, color="0.4", ls=":", lw=1, label="mean-motion predictor")
    ax.set(xscale="log", yscale="log", xlim=(lo, hi), ylim=(lo, hi),
           xlabel="validation tail: t_rel / mean motion's",
           ylabel="held-out drives: t_rel / mean motion's",
           title=title or "what the validation tails see")
    ticks = [v for v in (0.1, 0.2, 0.5, 1, 2, 5, 10, 20, 50, 100, 200, 500, 1000) if lo <= v <= hi]
    for axis in (ax.xaxis, ax.yaxis):  # plain numbers on the log axes, no minor labels
        axis.set_major_locator(FixedLocator(ticks))
        axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        axis.set_minor_formatter(NullFormatter())
    bar = ax.figure.colorbar(dots, ax=ax)
    ticks = np.unique(np.log2(sizes))
    bar.set_ticks(ticks, labels=[f"{2 ** t:,.0f}" for t in ticks])
    bar.set_label("distinct training pairs")
    ax.legend(fontsize=8, loc="lower right")
    ax.figure.tight_layout()
    return ax.figure
