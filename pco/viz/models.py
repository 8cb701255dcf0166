"""A network drawn from its own modules (notebook 03) and its training curves (notebook 04)."""

from __future__ import annotations

import numpy as np

# --- network architecture ---------------------------------------------------------------

_LAYER_COLOURS = {"conv": "#9ecae1", "shared": "#fdd0a2", "translation": "#a1d99b",
                  "orientation": "#dadaeb", "pose": "#fdae6b", "other": "#d9d9d9"}


def _traced_layers(model, x):
    """(qualified name, module, output shape) of every conv/linear, in execution order."""
    import torch
    from torch import nn

    traced, hooks = [], []
    for name, module in model.named_modules():
        if isinstance(module, (nn.Conv1d, nn.Conv2d, nn.Conv3d, nn.Linear, nn.LSTM)):
            hooks.append(module.register_forward_hook(
                lambda m, i, o, name=name: traced.append(
                    (name, m, tuple((o[0] if isinstance(o, tuple) else o).shape[1:])))))
    was_training = model.training
    model.eval()
    try:
        with torch.no_grad():
            model(x)
    finally:
        for h in hooks:
            h.remove()
        model.train(was_training)
    return traced


def _layer_label(name, module, shape):
    from torch import nn

    short = name.split(".")
    if isinstance(module, nn.Linear):
        return f"FC {module.out_features}", "linear"
    if isinstance(module, nn.LSTM):
        return f"LSTM x{module.num_layers}\n{module.hidden_size}", "linear"
    # the kernel as its size ("5x5"), the stride after it: the letter k is Eq. (6)'s weight
    size, s = "x".join(map(str, module.kernel_size)), module.stride[0]
    tag = next((p for p in reversed(short) if p.startswith("conv") or p.startswith("layer")),
               ".".join(short[-2:]))
    dims = "x".join(map(str, shape[1:]))
    return f"{tag}\n{module.out_channels} {size} s{s}\n{dims}", "conv"


def plot_architecture(model, x, title: str | None = None, width_per_layer: float = 1.05):
    """Draw a pose network from its own modules, with shapes from a real forward pass of ``x``.

    One row per supervised sub-network (DeepPCO: Translation Sub-Network above,
    FlowNet Orientation Sub-Network below), a box per conv / FC layer with its
    channels, kernel, stride and output map, the two FC branches of each head
    split (translation up, orientation down) and, for DeepPCO, the final
    concatenation of translation from row 1 and orientation from row 2 (Fig. 2).
    """
    import matplotlib.pyplot as plt
    from matplotlib.patches import FancyBboxPatch

    traced = _traced_layers(model, x)
    groups = list(dict.fromkeys(n.split(".")[0] for n, *_ in traced))
    subnets = [g for g in groups if any(n.startswith(g + ".head") for n, *_ in traced)]
    rows = subnets if len(subnets) > 1 else [None]
    n_cols = max(sum(1 for n, *_ in traced if row is None or n.split(".")[0] == row)
                 for row in rows) + 3
    fig, ax = plt.subplots(figsize=(max(8.0, n_cols * width_per_layer), 2.6 * len(rows) + 0.8))
    row_ends = []

    def box(cx, cy, text, colour, w=0.9, h=1.0):
        ax.add_patch(FancyBboxPatch((cx - w / 2, cy - h / 2), w, h, boxstyle="round,pad=0.03",
                                    fc=colour, ec="0.3", lw=0.8))
        ax.text(cx, cy, text, ha="center", va="center", fontsize=6.5)

    def arrow(x0, y0, x1, y1, colour="0.3"):
        ax.annotate("", (x1, y1), (x0, y0), arrowprops=dict(arrowstyle="->", color=colour, lw=0.8))

    in_shape = "x".join(map(str, x.shape[1:]))
    y_in = -(len(rows) - 1) * 2.6 / 2
    box(0, y_in, f"input\n{in_shape}", "white")
    for r, row in enumerate(rows):
        y = -r * 2.6
        layers = [t for t in traced if row is None or t[0].split(".")[0] == row]
        col, prev, ends = 1.2, (0.45, y_in), {}
        first_in = getattr(layers[0][1], "in_channels", x.shape[1]) if layers else x.shape[1]
        if x.dim() == 4 and first_in == 3 * x.shape[1]:  # FlowNet's [a,a,a,b,b,b]
            box(col, y, f"replicate x3\n{first_in}x{in_shape.split('x', 1)[1]}", "white")
            arrow(*prev, col - 0.45, y)
            prev, col = (col + 0.45, y), col + 1.1
        branch_col = {}  # the two FC branches share columns, one above the other
        for name, module, shape in layers:
            label, kind = _layer_label(name, module, shape)
            role = next((p for p in ("shared", "translation", "orientation", "pose")
                         if f"head.{p}" in name), "conv" if kind == "conv" else "other")
            dy = {"translation": 0.62, "orientation": -0.62}.get(role, 0.0)
            if dy:
                c = branch_col.setdefault(role, col)
                start = ends.get(role, ends.get("shared", prev))
                branch_col[role] = c + 1.1
            else:
                c, start = col, prev
                col += 1.1
            box(c, y + dy, label, _LAYER_COLOURS[role], h=0.55 if dy else 1.0)
            arrow(*start, c - 0.45, y + dy)
            ends[role] = (c + 0.45, y + dy)
            if not dy:
                prev = ends[role]
        col = max([col, *branch_col.values()])
        ends.setdefault("out", prev)
        ax.text(0.9, y + 0.95, (row or type(model).__name__), fontsize=8, weight="bold")
        row_ends.append((ends, col))
    right = max(c for _, c in row_ends) + 0.3
    if len(rows) == 2:
        yc = -1.3
        box(right, yc, "concat\n[p from row 1,\n q from row 2]\n6-DoF", "#fee391", w=1.1, h=1.3)
        arrow(*row_ends[0][0].get("translation", row_ends[0][0]["out"]), right - 0.55, yc + 0.3,
              "tab:green")
        arrow(*row_ends[1][0].get("orientation", row_ends[1][0]["out"]), right - 0.55, yc - 0.3,
              "tab:purple")
        ax.text(right, 0.9, "unused at inference:\nrow 1's q, row 2's p\n(trained: 6-DoF loss)",
                ha="center", fontsize=6.5, color="0.4")
    else:
        box(right, y_in, f"output\n{'x'.join(map(str, traced[-1][2]))}", "#fee391")
        arrow(*row_ends[-1][0]["out"], right - 0.45, y_in)
    ax.set(xlim=(-0.6, right + 0.8), ylim=(-(len(rows) - 1) * 2.6 - 1.2, 1.4))
    ax.set_axis_off()
    ax.set_title(title or f"{type(model).__name__}: layers and output shapes for input {in_shape}",
                 fontsize=9)
    return fig


# --- training (notebook 04) -----------------------------------------------------------------


def plot_history(history: list[dict], axes=None, title: str | None = None):
    """Loss curves of a run: train and validation loss (Eq. 6) per epoch, and the validation RMSE.

    ``history`` is ``pco.training.runs.read_metrics(run_dir)`` (or ``Run.history``); the best
    epoch (the one kept in ``best.pt``) is marked.
    """
    import matplotlib.pyplot as plt

    if axes is None:
        _, axes = plt.subplots(1, 2, figsize=(10, 3.5))
    epoch = np.array([h["epoch"] for h in history])
    train = np.array([h["train_loss"] for h in history], dtype=float)
    val = np.array([np.nan if h.get("val_loss") is None else h["val_loss"] for h in history])
    axes[0].plot(epoch, train, "o-", ms=4, label="train")
    if np.isfinite(val).any():
        axes[0].plot(epoch, val, "s-", ms=4, label="validation")
        axes[1].plot(epoch, [h.get("val_t_rmse_m", np.nan) for h in history], "o-", ms=4,
                     label="translation (m)")
        axes[1].plot(epoch, [h.get("val_r_rmse_deg", np.nan) for h in history], "s-", ms=4,
                     label="rotation (deg)")
    best = [h["epoch"] for h in history if h.get("best")]
    if best:
        axes[0].axvline(best[-1], color="0.5", ls=":", label=f"best epoch {best[-1]}")
    axes[0].set(xlabel="epoch", ylabel="loss (Eq. 6)", yscale="log", title="loss")
    axes[1].set(xlabel="epoch", ylabel="validation RMSE", title="validation error")
    for ax in axes:
        ax.legend(loc="best", fontsize=8)
        ax.xaxis.get_major_locator().set_params(integer=True)
    axes[0].figure.suptitle(title or "training history")
    axes[0].figure.tight_layout()
    return axes[0].figure
