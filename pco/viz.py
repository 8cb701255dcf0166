"""Figures for the notebooks: matplotlib plots, pyvista scenes, ipywidgets explorers.

Plotting boilerplate lives here so that the notebooks keep only what they teach
(Labbe's ``kf_book`` keeps its plotting helpers the same way). Every function
returns its figure or plotter so a notebook can restyle it or save it.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

# --- point clouds -----------------------------------------------------------------------


def plot_birds_eye(points: np.ndarray, ax=None, extent: float = 60.0, s: float = 0.2,
                   title: str | None = None):
    """Top view of a scan (x forward up the page, y left), coloured by height."""
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(6, 6))
    near = (np.abs(points[:, 0]) < extent) & (np.abs(points[:, 1]) < extent)
    p = points[near]
    sc = ax.scatter(-p[:, 1], p[:, 0], c=p[:, 2], s=s, cmap="viridis", vmin=-2.5, vmax=3.0,
                    linewidths=0)
    ax.plot(0, 0, "r^", ms=8, label="sensor")
    ax.set(xlabel="-y (m, right)", ylabel="x (m, forward)", aspect="equal",
           xlim=(-extent, extent), ylim=(-extent, extent),
           title=title or f"{len(points):,} points, bird's-eye view")
    ax.figure.colorbar(sc, ax=ax, label="z (m)", shrink=0.8)
    return ax.figure


def cloud_plotter(points: np.ndarray, scalars: str = "z", point_size: float = 2.0,
                  window_size=(900, 500), plotter=None):
    """A pyvista scene of a scan coloured by height or reflectance (``.show()`` it).

    In JupyterLab it is interactive (trame); under nbval it renders a static PNG
    (``pco.setup_notebook`` chooses the backend).
    """
    import pyvista as pv

    cloud = pv.PolyData(np.ascontiguousarray(points[:, :3], dtype=np.float32))
    values = points[:, 2] if scalars == "z" else points[:, 3]
    cloud["z (m)" if scalars == "z" else "reflectance"] = values
    pl = plotter or pv.Plotter(window_size=list(window_size))
    pl.add_points(cloud, render_points_as_spheres=False, point_size=point_size, cmap="viridis",
                  clim=(-2.5, 3.0) if scalars == "z" else (0.0, 1.0))
    pl.add_axes()
    pl.camera_position = [(-35.0, -25.0, 30.0), (8.0, 0.0, 0.0), (0.0, 0.0, 1.0)]
    return pl


# --- coordinate frames (notebook 01) ----------------------------------------------------

_AXIS_COLOURS = ("tab:red", "tab:green", "tab:blue")


def plot_frames(frames: dict[str, np.ndarray], point=None, length: float = 2.5,
                car: bool = True, title: str | None = None):
    """One 3-D panel per coordinate frame, the same view of the world in each.

    ``frames`` maps a name to the frame's pose in world (here Velodyne) coordinates,
    a 4x4 whose columns are its x, y, z axes and its origin. Each panel draws that
    frame's axes (x red, y green, z blue) and, with ``point`` (world xyz), the point
    and its coordinates *in that frame*, ``inv(T) @ p``. ``car``: a 4.5 m x 1.8 m
    footprint on the road, 1.73 m below the sensor, its front 1.8 m ahead of it.
    """
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(5.2 * len(frames), 5.0))
    for i, (name, T) in enumerate(frames.items()):
        ax = fig.add_subplot(1, len(frames), i + 1, projection="3d")
        T = np.asarray(T, dtype=float)
        origin = T[:3, 3]
        for axis in range(3):
            tip = origin + length * T[:3, axis]
            ax.quiver(*origin, *(tip - origin), color=_AXIS_COLOURS[axis], lw=2.0,
                      arrow_length_ratio=0.15)
            ax.text(*(origin + 1.15 * length * T[:3, axis]), "xyz"[axis], color=_AXIS_COLOURS[axis],
                    fontsize=12, weight="bold")
        if car:
            xs, ys = [-2.7, 1.8, 1.8, -2.7, -2.7], [0.9, 0.9, -0.9, -0.9, 0.9]
            ax.plot(xs, ys, [-1.73] * 5, color="0.5", lw=1.0)
            ax.text(1.9, 0.0, -1.73, "front", color="0.4", fontsize=8)
        label = f"{name} frame"
        if point is not None:
            p = np.asarray(point, dtype=float)[:3]
            local = (np.linalg.inv(T) @ np.r_[p, 1.0])[:3]
            ax.plot(*np.c_[origin, p], ls="--", color="0.3", lw=1.0)
            ax.scatter(*p, color="k", s=25)
            ax.text(*p, "  p", fontsize=10)
            label += "\np = (" + ", ".join(f"{v:.2f}" for v in local) + ") m"
        ax.set(xlim=(-3, 8), ylim=(-4, 4), zlim=(-2, 3), xlabel="forward (m)",
               ylabel="left (m)", zlabel="up (m)")
        ax.set_box_aspect((11, 8, 5))
        ax.view_init(elev=20, azim=-155)  # from behind and to the right of the car
        ax.set_title(label, fontsize=10)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


# --- trajectories -----------------------------------------------------------------------


def plot_trajectories(trajectories: dict[str, np.ndarray], ax=None, title: str | None = None):
    """Top view (x-y) of one or more (N, 4, 4) Velodyne-frame trajectories."""
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(6, 6))
    for i, (name, poses) in enumerate(trajectories.items()):
        xy = poses[:, :2, 3]
        style = dict(color="k", lw=2.0) if name.lower().startswith("ground") else dict(lw=1.4)
        ax.plot(xy[:, 0], xy[:, 1], label=name, **style)
        if i == 0:
            ax.plot(*xy[0], "go", ms=7, label="start")
    ax.set(xlabel="x (m)", ylabel="y (m)", aspect="equal", title=title or "trajectory (top view)")
    ax.legend(loc="best", fontsize=8)
    return ax.figure


# --- folders ----------------------------------------------------------------------------


def folder_tree(root, max_entries: int = 3, depth: int = 4) -> str:
    """The KITTI folder drawn as a tree, long listings elided (``print`` it)."""
    from pathlib import Path

    root = Path(root)
    lines = [f"{root}/"]

    def walk(folder: Path, prefix: str, level: int) -> None:
        entries = sorted(p for p in folder.iterdir() if not p.name.startswith("."))
        shown = entries if len(entries) <= 2 * max_entries else entries[:max_entries] + entries[-1:]
        for i, p in enumerate(shown):
            last = i == len(shown) - 1
            if len(shown) < len(entries) and i == max_entries:
                lines.append(f"{prefix}├── ... ({len(entries) - max_entries - 1} more)")
            lines.append(f"{prefix}{'└── ' if last else '├── '}{p.name}{'/' if p.is_dir() else ''}")
            if p.is_dir() and level < depth:
                walk(p, prefix + ("    " if last else "│   "), level + 1)

    walk(root, "", 1)
    return "\n".join(lines)


# --- evaluation ---------------------------------------------------------------------------


def plot_per_frame_errors(gt_rel_6dof: np.ndarray, predictions: dict[str, np.ndarray],
                          axes=None, title: str | None = None):
    """Translation (m) and rotation (deg) error of every pair, one line per model.

    ``predictions`` maps a model name to its (M, 6) relative poses [t, euler (rad)]; the
    errors are ``pco.evaluate.per_frame_errors`` (Table I's t_rel is their RMS / sqrt(3)).
    """
    import matplotlib.pyplot as plt

    from pco.evaluate import per_frame_errors

    if axes is None:
        _, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    for name, pred in predictions.items():
        err = per_frame_errors(gt_rel_6dof, pred)
        axes[0].plot(err["t_err_m"], lw=1.0, label=name)
        axes[1].plot(err["r_err_deg"], lw=1.0, label=name)
    axes[0].set(ylabel="translation error (m)", title=title or "per-frame relative pose error")
    axes[1].set(ylabel="rotation error (deg)", xlabel="frame pair")
    axes[0].legend(loc="best", fontsize=8)
    return axes[0].figure


def plot_error_vs_length(curves: dict[str, dict], axes=None, title: str | None = None):
    """KITTI drift per segment length: t_err (%) and r_err (deg/100 m) vs 100..800 m.

    ``curves`` maps a model name to ``pco.evaluate.kitti_segment_errors(...)``.
    """
    import matplotlib.pyplot as plt

    if axes is None:
        _, axes = plt.subplots(1, 2, figsize=(10, 3.5))
    for name, c in curves.items():
        axes[0].plot(c["length_m"], c["t_err_pct"], "o-", ms=4, label=name)
        axes[1].plot(c["length_m"], c["r_err_deg_per_100m"], "o-", ms=4, label=name)
    axes[0].set(xlabel="segment length (m)", ylabel="translation error (%)")
    axes[1].set(xlabel="segment length (m)", ylabel="rotation error (deg/100 m)")
    for ax in axes:
        ax.set_ylim(bottom=0)
    axes[0].legend(loc="best", fontsize=8)
    axes[0].figure.suptitle(title or "KITTI drift vs segment length")
    return axes[0].figure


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
    k, s = module.kernel_size[0], module.stride[0]
    tag = next((p for p in reversed(short) if p.startswith("conv") or p.startswith("layer")),
               ".".join(short[-2:]))
    dims = "x".join(map(str, shape[1:]))
    return f"{tag}\n{module.out_channels} k{k} s{s}\n{dims}", "conv"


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


# --- encodings (notebook 02) --------------------------------------------------------------


AZIMUTH_LABELS = {180: "behind", 90: "left", 0: "front", -90: "right", -180: "behind"}


@dataclass
class Panel:
    """One 2-D encoding to draw: its image, where it lies and what a value means.

    ``extent`` = (left, right, bottom, top) in axis units (degrees, metres); None draws
    pixel indices. Either way one axis unit is as long as the other (unless ``aspect``
    says otherwise), so every encoding keeps its own aspect ratio. ``ticks`` /
    ``colorbar_ticks`` map positions to labels.
    """

    image: np.ndarray
    extent: tuple | None = None
    xlabel: str = "column"
    ylabel: str = "row"
    colorbar: str = "pixel value"
    ticks: dict | None = None
    colorbar_ticks: dict | None = None
    vmin: float | None = None
    vmax: float | None = None
    aspect: float = 1.0  # drawn length of a y unit / an x unit; 1: true proportions


def depth_ticks(max_range: float, normalization: str = "inverse", n: int = 5) -> dict:
    """uint8 value -> "r m" label of ``n`` round ranges (``common.quantize_depth`` forwards)."""
    step = float(np.round(max_range / (n - 1), -1 if max_range >= 40 else 0)) or max_range / (n - 1)
    ranges = np.arange(0.0, max_range + 1e-6, step)
    share = ranges / max_range
    values = 255.0 * (1.0 - share) if normalization == "inverse" else 255.0 * share
    return {float(np.clip(v, 1.0, 255.0)): f"{r:g}" for v, r in zip(values, ranges)}


def panoramic_panel(image, fov_up: float = 2.0, fov_down: float = -24.9, max_range: float = 120.0,
                    normalization: str = "inverse", *, cfg=None, unit: str = "value",
                    stretch: float = 1.0, height=None, width=None) -> Panel:
    """A panoramic (or range) image on its angles: azimuth +180 (behind) ... -180, elevation.

    Column 0 is straight behind, the middle straight ahead, left on the left (Eq. 3 from
    pi); ``unit="m"`` for a float range image, else the uint8 depth with ticks in metres.
    Takes ``pco.encodings.panoramic``'s keywords (``height``/``width`` come from the image);
    ``stretch`` > 1 draws the elevation that many times taller than true.
    """
    if cfg is not None:
        fov_up, fov_down, max_range = cfg.fov_up, cfg.fov_down, cfg.max_range
        normalization = getattr(cfg, "normalization", normalization)
    metres = unit == "m"
    return Panel(np.asarray(image), extent=(180.0, -180.0, fov_down, fov_up),
                 xlabel="azimuth (deg)", ylabel="elevation (deg)",
                 colorbar="range (m)" if metres else "depth (m)",
                 ticks={a: f"{name} {a:+d}" if abs(a) != 180 else f"{name}"
                        for a, name in AZIMUTH_LABELS.items()},
                 colorbar_ticks=None if metres else depth_ticks(max_range, normalization),
                 vmin=None if metres else 1, vmax=None if metres else 255, aspect=stretch)


def front_view_panel(image, hfov: float = 90.0, fov_up: float = 2.0, fov_down: float = -24.9,
                     max_range: float = 120.0, normalization: str = "inverse") -> Panel:
    """A front view on its image plane (y/x, z/x at unit focal length), ticks in degrees."""
    half = np.tan(np.radians(hfov / 2))
    angles = [a for a in (-60, -45, -30, -15, 0, 15, 30, 45, 60) if abs(a) < hfov / 2 + 1e-6]
    return Panel(np.asarray(image),
                 extent=(half, -half, np.tan(np.radians(fov_down)), np.tan(np.radians(fov_up))),
                 xlabel="azimuth (deg, left +; pinhole: spaced by tan)", ylabel="z / x",
                 colorbar="depth along x (m)",
                 ticks={float(np.tan(np.radians(a))): f"{a:+d}" for a in angles},
                 colorbar_ticks=depth_ticks(max_range, normalization), vmin=1, vmax=255)


def top_view_panel(channel, extent=(-40.0, 40.0, -40.0, 40.0), z_range=None) -> Panel:
    """One channel of a top view in metres: forward up the page, left on the left.

    With ``z_range`` the channel is the highest-point channel and is drawn as z (m);
    without, the density channel (``views.DENSITY_SATURATION``) as points per cell.
    """
    from pco.encodings.views import DENSITY_SATURATION

    x0, x1, y0, y1 = extent
    channel = np.asarray(channel, dtype=float)
    if z_range is not None:
        z0, z1 = z_range
        shown = np.where(channel > 0, z0 + channel * (z1 - z0), 0.0)
        label, cticks, lo, hi = "highest point z (m)", None, z0, z1
    else:
        shown = channel
        counts = [c for c in (1, 2, 4, 8, 16, 32, 64) if c <= DENSITY_SATURATION]
        cticks = {float(np.log1p(c) / np.log1p(DENSITY_SATURATION)): str(c) for c in counts}
        label, lo, hi = "points per cell", 0.0, 1.0
    return Panel(shown, extent=(-y1, -y0, x0, x1), xlabel="-y (m, right)", ylabel="x (m, forward)",
                 colorbar=label, colorbar_ticks=cticks, vmin=lo, vmax=hi)


def _as_panel(img) -> Panel:
    if isinstance(img, Panel):
        return img
    img = np.asarray(img)
    return Panel(img[0] if img.ndim == 3 else img)


def plot_encodings(panels: dict, stats: dict | None = None, width: float = 12.0, fig=None,
                   max_height: float = 5.0):
    """One row per 2-D encoding, each at its own aspect ratio with a colour bar.

    ``panels`` maps a title to a ``Panel`` (``panoramic_panel``, ``front_view_panel``,
    ``top_view_panel``) or to a bare (H, W) image (or the first channel of a (C, H, W)
    one), drawn in pixels. ``stats`` (name -> EncodingStats) adds the coverage to each
    title. Empty pixels (0) are drawn black so that the holes an encoding leaves show.
    ``fig``: draw into this (e.g. a ``matplotlib.figure.Figure`` pyplot never shows).
    """
    import matplotlib.pyplot as plt

    if fig is None:
        fig = plt.figure()
    panels = {name: _as_panel(p) for name, p in panels.items()}
    plot_width = width - 1.6  # room for the row labels and the colour bar
    heights = []
    for p in panels.values():
        left, right, bottom, top = p.extent or (0, p.image.shape[1], p.image.shape[0], 0)
        drawn = plot_width * p.aspect * abs(top - bottom) / abs(right - left)
        heights.append(min(drawn, max_height) + 1.1)
    fig.set_size_inches(width, sum(heights))
    axes = fig.subplots(len(panels), 1, squeeze=False, gridspec_kw={"height_ratios": heights})
    for ax, (name, p) in zip(axes[:, 0], panels.items()):
        title = f"{name}  {p.image.shape[0]}x{p.image.shape[1]}"
        if stats and name in stats:
            s = stats[name]
            title += f"  |  {100 * s.coverage:.1f}% filled, {s.kept:,} of {s.points:,} points kept"
        draw_panel(ax, p, title)
    with warnings.catch_warnings():  # the colour bars follow their images: tight_layout skips them
        warnings.filterwarnings("ignore", message="This figure includes Axes that are not")
        fig.tight_layout()
    return fig


def draw_panel(ax, panel, title: str = ""):
    """Draw one ``Panel`` (or bare image) into ``ax`` with its colour bar; returns the image."""
    import matplotlib.pyplot as plt
    from mpl_toolkits.axes_grid1.inset_locator import inset_axes

    p = _as_panel(panel)
    cmap = plt.get_cmap("viridis").with_extremes(bad="black")
    im = ax.imshow(np.ma.masked_equal(p.image, 0), cmap=cmap, aspect=p.aspect,
                   interpolation="nearest", extent=p.extent, vmin=p.vmin, vmax=p.vmax)
    ax.set_title(title, fontsize=9, loc="left")
    ax.set_xlabel(p.xlabel, fontsize=8)
    ax.set_ylabel(p.ylabel, fontsize=8)
    ax.tick_params(labelsize=7)
    ax.grid(False)
    if p.ticks:
        ax.set_xticks(list(p.ticks), list(p.ticks.values()))
    # 0.15 inch wide, beside the image as drawn (its aspect may leave the axes box wider)
    cax = inset_axes(ax, width=0.15, height="100%", loc="lower left", borderpad=0,
                     bbox_to_anchor=(1.015, 0.0, 1.0, 1.0), bbox_transform=ax.transAxes)
    bar = ax.figure.colorbar(im, cax=cax)
    bar.set_label(p.colorbar, fontsize=7)
    bar.ax.tick_params(labelsize=7)
    if p.colorbar_ticks:
        bar.set_ticks(list(p.colorbar_ticks), labels=list(p.colorbar_ticks.values()))
    return im


def pointgrid_plotter(grid: np.ndarray, extent, window_size=(900, 500), plotter=None,
                      points: bool = True):
    """A pyvista scene of a PointGrid tensor (3K + 1, X, Y, Z): occupied voxels and their points.

    ``extent`` = (x_min, x_max, y_min, y_max, z_min, z_max) m (``cfg.encoding.grid_extent``).
    The voxels are drawn as translucent cubes; with ``points`` each cell's K stored points
    are put back at ``cell_min + local * cell_size``.
    """
    import pyvista as pv

    grid = np.asarray(grid)
    C, X, Y, Z = grid.shape
    K = (C - 1) // 3
    lo = np.asarray(extent, dtype=float)[::2]
    size = (np.asarray(extent, dtype=float)[1::2] - lo) / np.array([X, Y, Z])
    volume = pv.ImageData(dimensions=(X + 1, Y + 1, Z + 1), spacing=tuple(size), origin=tuple(lo))
    volume.cell_data["occupied"] = grid[-1].ravel(order="F")
    voxels = volume.threshold(0.5, scalars="occupied")
    pl = plotter or pv.Plotter(window_size=list(window_size))
    if voxels.n_cells:
        centres = voxels.cell_centers().points
        pl.add_mesh(voxels, scalars=centres[:, 2], cmap="viridis", opacity=0.35,
                    show_edges=True, edge_color="gray", scalar_bar_args={"title": "z (m)"})
    if points:
        ix, iy, iz = np.nonzero(grid[-1])
        local = grid[:-1, ix, iy, iz].reshape(K, 3, -1).transpose(0, 2, 1).reshape(-1, 3)
        base = np.tile(lo + np.stack([ix, iy, iz], 1) * size, (K, 1))
        if len(base):
            pl.add_points(pv.PolyData((base + local * size).astype(np.float32)), color="black",
                          point_size=2.0, render_points_as_spheres=False)
    pl.add_axes()
    pl.camera_position = [(-35.0, -25.0, 30.0), (8.0, 0.0, 0.0), (0.0, 0.0, 1.0)]
    return pl


class EncodingExplorer:
    """Sliders and dropdowns over one sequence's scans -> the encoded image and its coverage.

    ``widget`` is the ipywidgets box (displayed when the explorer is the cell's value);
    only the controls that apply to the chosen encoding are shown (``APPLIES``).
    ``update()`` re-encodes the current scan with the current settings, redraws, and
    returns the figure, so it also renders once statically (nbval, exported HTML);
    ``image`` and ``stats`` hold the last result. Every explorer owns its widgets:
    nothing but the reader (or this explorer's own ``controls``) moves them.
    """

    ENCODINGS = ("panoramic", "front view", "top view")
    APPLIES = {  # controls besides frame and encoding, per encoding
        "panoramic": ("height", "width", "fov", "max_range", "normalization"),
        "front view": ("height", "width", "hfov", "fov", "max_range", "normalization"),
        "top view": ("cells", "reach"),
    }

    def __init__(self, dataset, cfg, frame: int = 0):
        import ipywidgets as w

        e = getattr(cfg, "encoding", cfg)
        self.dataset, self.image, self.stats, self.figure = dataset, None, None, None

        def style():  # a Layout per control: a shared one would hide them all at once
            return dict(continuous_update=False, style={"description_width": "150px"},
                        layout=w.Layout(width="440px"))

        reach = float(e.grid_extent[1])
        self.controls = dict(
            frame=w.IntSlider(value=frame, min=0, max=len(dataset) - 1, description="frame",
                              **style()),
            encoding=w.Dropdown(options=self.ENCODINGS, value="panoramic",
                                description="encoding", **style()),
            height=w.IntSlider(value=e.height, min=4, max=128, description="rows (pixels)",
                               **style()),
            width=w.IntSlider(value=e.width, min=32, max=2048, step=16,
                              description="columns (pixels)", **style()),
            fov=w.FloatRangeSlider(value=(e.fov_down, e.fov_up), min=-40.0, max=20.0, step=0.1,
                                   description="vertical FOV (deg)", **style()),
            hfov=w.FloatSlider(value=90.0, min=20.0, max=170.0, step=5.0,
                               description="horizontal FOV (deg)", **style()),
            max_range=w.FloatSlider(value=e.max_range, min=5.0, max=200.0, step=5.0,
                                    description="max range (m)", **style()),
            normalization=w.Dropdown(options=(("inverse: near bright", "inverse"),
                                              ("linear: far bright", "linear")),
                                     value=e.normalization, description="depth to value",
                                     **style()),
            cells=w.IntSlider(value=256, min=32, max=512, step=16,
                              description="cells per side", **style()),
            reach=w.FloatSlider(value=reach, min=10.0, max=80.0, step=5.0,
                                description="half-width (m)", **style()),
        )
        self.numbers = w.HTML()
        self.out = w.Output()
        for control in self.controls.values():
            control.observe(lambda _change: self.update(), names="value")
        self.widget = w.VBox([w.HBox([w.VBox(list(self.controls.values())), self.numbers]),
                              self.out])
        self.update()  # drawn once now, so a static render (nbval, HTML export) shows it

    def settings(self) -> dict:
        c = {k: v.value for k, v in self.controls.items()}
        c["fov_down"], c["fov_up"] = c.pop("fov")
        return c

    def encode(self, points, s: dict):
        """(image, stats) of ``points`` under the settings ``s`` (a ``settings()`` dict)."""
        from pco.encodings import front_view, panoramic, top_view

        if s["encoding"] == "panoramic":
            return panoramic(points, s["height"], s["width"], s["fov_up"], s["fov_down"],
                             s["max_range"], s["normalization"], return_stats=True)
        if s["encoding"] == "front view":
            return front_view(points, s["height"], s["width"], hfov=s["hfov"], fov_up=s["fov_up"],
                              fov_down=s["fov_down"], max_range=s["max_range"],
                              normalization=s["normalization"], return_stats=True)
        reach = s["reach"]  # a bird's-eye grid of cells x cells over +-reach
        return top_view(points, extent=(-reach, reach, -reach, reach),
                        resolution=2 * reach / s["cells"], return_stats=True)

    def panel(self, s: dict) -> Panel:
        """The last image as a ``Panel`` at its own aspect ratio, with units."""
        if s["encoding"] == "panoramic":
            return panoramic_panel(self.image, s["fov_up"], s["fov_down"], s["max_range"],
                                   s["normalization"])
        if s["encoding"] == "front view":
            return front_view_panel(self.image, s["hfov"], s["fov_up"], s["fov_down"],
                                    s["max_range"], s["normalization"])
        r = s["reach"]
        return top_view_panel(self.image[0], (-r, r, -r, r), z_range=(-3.0, 3.0))

    def update(self):
        from IPython.display import display
        from matplotlib.figure import Figure

        s = self.settings()
        shown = {"frame", "encoding", *self.APPLIES[s["encoding"]]}
        for name, control in self.controls.items():
            control.layout.display = None if name in shown else "none"
        self.image, self.stats = self.encode(self.dataset[s["frame"]], s)
        st = self.stats
        unit = "cells" if s["encoding"] == "top view" else "pixels"
        lost = ("lost under a higher point in the same cell" if unit == "cells"
                else "lost to a nearer point in the same pixel")
        self.numbers.value = (
            f"<b>coverage {100 * st.coverage:.1f}%</b> of {st.cells:,} {unit} filled<br>"
            f"{st.kept:,} of {st.points:,} points kept<br>{st.lost:,} {lost}<br>"
            f"{st.outside:,} outside the view" + (f", {st.clipped:,} clipped to the max range"
                                                  if unit == "pixels" else ""))
        # a bare Figure: pyplot never shows it by itself, only the Output widget does
        fig = plot_encodings({f"{s['encoding']}, frame {s['frame']}": self.panel(s)}, fig=Figure(),
                             width=10.0, max_height=4.5)
        self.figure = fig
        with self.out:
            self.out.clear_output(wait=True)
            display(fig)
        return fig

    def _ipython_display_(self):
        from IPython.display import display

        display(self.widget)


def encoding_explorer(dataset, cfg, frame: int = 0) -> EncodingExplorer:
    """The interactive encoding explorer of notebook 02 over a ``KittiOdometry`` sequence."""
    return EncodingExplorer(dataset, cfg, frame)


# --- training (notebook 04) -----------------------------------------------------------------


def plot_history(history: list[dict], axes=None, title: str | None = None):
    """Loss curves of a run: train and validation loss (Eq. 6) per epoch, and the validation RMSE.

    ``history`` is ``pco.runs.read_metrics(run_dir)`` (or ``Run.history``); the best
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


# --- ablations: run-to-run spread -------------------------------------------------------


def plot_seed_spread(runs: dict, sequences=None, metrics=("t_rel_m", "r_rel_deg"), axes=None,
                     labels: dict | None = None, reference: dict | None = None,
                     reference_label: str = "mean motion", title: str | None = None):
    """Each seed's value as a point and the mean ± std (ddof 1) as a bar, one panel per column.

    ``runs`` maps model -> [sequence -> metrics] per seed (``pco.experiments.model_results``);
    panels are (sequence, metric), models along x, as in Tables II and III (Section V-F).
    ``reference`` (sequence -> metrics, e.g. the mean-motion predictor's) is drawn as a
    dashed line, the floor a learned model has to get below.
    """
    import matplotlib.pyplot as plt

    from pco.ablations import seed_stats
    from pco.tables import HEADERS

    stats = seed_stats(runs, sequences, metrics)
    columns = list(dict.fromkeys((s, m) for _, s, m in stats.index))
    if axes is None:
        _, axes = plt.subplots(1, len(columns), figsize=(2.6 * len(columns), 3.2), squeeze=False)
        axes = axes[0]
    names = list(runs)
    metric_of = {HEADERS[m]: m for m in metrics}
    for ax, (seq, header) in zip(axes, columns):
        for x, model in enumerate(names):
            v = [r[seq][metric_of[header]] for r in runs[model]]
            jitter = np.linspace(-0.12, 0.12, len(v)) if len(v) > 1 else np.zeros(1)
            ax.plot(x + jitter, v, "o", ms=4, alpha=0.6, color=f"C{x}")
            row = stats.loc[(model, seq, header)]
            ax.errorbar(x + 0.3, row["mean"], yerr=0.0 if np.isnan(row["std"]) else row["std"],
                        fmt="_", ms=14, capsize=4, color="k")
        ax.set_xticks(range(len(names)), [(labels or {}).get(n, n) for n in names], rotation=30,
                      ha="right", fontsize=8)
        if reference is not None:
            ax.axhline(reference[seq][metric_of[header]], color="0.4", ls="--", lw=1,
                       label=reference_label)
        ax.set(title=f"{seq}: {header}", xlim=(-0.5, len(names) - 0.2))
        ax.set_ylim(bottom=0)
    if reference is not None:
        axes[0].legend(loc="lower left", fontsize=8)
    axes[0].figure.suptitle(title or "run-to-run spread: seeds (points), mean ± std (bars)")
    axes[0].figure.tight_layout()
    return axes[0].figure


# --- beyond the paper: the learned prior (07) and the corruption curves (08) ------------

METHOD_STYLE = {"deeppco": dict(color="tab:blue", marker="o"),
                "kiss-icp": dict(color="tab:orange", marker="s"),
                "kiss-icp + deeppco": dict(color="tab:green", marker="^"),
                "deeppco augmented": dict(color="tab:purple", marker="D")}


def plot_prior_trajectories(trajectories: dict[str, dict], names=None, width: float = 4.2):
    """Top views of the study's drives (``pco.learned_prior.study``), one panel per drive:
    the ground truth and each odometry."""
    import matplotlib.pyplot as plt

    names = list(names or trajectories)
    fig, axes = plt.subplots(1, len(names), figsize=(width * len(names), width + 0.6),
                             squeeze=False)
    for ax, name in zip(axes[0], names):
        runs = trajectories[name]
        plot_trajectories({"ground truth": runs["ground truth"],
                           **{m: p for m, p in runs.items() if m != "ground truth"}},
                          ax=ax, title=name)
        ax.set_aspect("equal", adjustable="datalim")  # square panels, metres equal both ways
        ax.get_legend().remove()
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=len(labels), fontsize=9)
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    return fig


def plot_error_vs_skip(rows: list[dict], sequence: str, axes=None):
    """KITTI t_err and registration failures against the frame skip, per method."""
    import matplotlib.pyplot as plt

    rows = [r for r in rows if r["drive"].startswith(f"{sequence},")]
    if axes is None:
        _, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    for method in dict.fromkeys(r["method"] for r in rows):
        mine = sorted((r for r in rows if r["method"] == method), key=lambda r: r["skip"])
        skips = [r["skip"] for r in mine]
        style = METHOD_STYLE.get(method, {})
        axes[0].plot(skips, [r["t_err_pct"] for r in mine], label=method, **style)
        axes[1].plot(skips, [100 * r["failures"] / max(r["frames"] - 1, 1) for r in mine],
                     label=method, **style)
    axes[0].set(xlabel="every k-th scan kept", ylabel="KITTI t_err (%)", yscale="log",
                title=f"drive {sequence}: drift against frame skip")
    axes[1].set(xlabel="every k-th scan kept", ylabel="failed frames (% of pairs)",
                title="registration failures (> 0.5 m or 2 deg)")
    for ax in axes:
        ax.set_xticks(sorted({r["skip"] for r in rows}))
        ax.legend(fontsize=8)
    axes[0].figure.tight_layout()
    return axes[0].figure


def plot_corruption_curves(rows: list[dict], kind: str, axes=None):
    """t_rel and KITTI t_err against the level of one corruption, per method and drive
    (``pco.robustness.study``); the first point of every curve is the clean scan."""
    import matplotlib.pyplot as plt

    rows = [r for r in rows if r["kind"] == kind]
    levels = sorted({r["level"] for r in rows}, key=lambda v: -v if kind in ("beams", "fog") else v)
    labels = ["clear" if np.isinf(v) else f"{v:g}" for v in levels]
    if axes is None:
        _, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    drives = list(dict.fromkeys(r["sequence"] for r in rows))
    for method in dict.fromkeys(r["method"] for r in rows):
        for seq, line in zip(drives, ("-", "--", ":")):
            mine = {r["level"]: r for r in rows if r["method"] == method and r["sequence"] == seq}
            x = [i for i, v in enumerate(levels) if v in mine]
            for ax, key in zip(axes, ("t_rel_m", "t_err_pct")):
                ax.plot(x, [mine[levels[i]][key] for i in x], ls=line,
                        label=f"{method}, {seq}", **METHOD_STYLE.get(method, {}))
    unit = rows[0]["unit"] if rows else ""
    for ax, (label, scale) in zip(axes, (("t_rel (m)", "linear"), ("KITTI t_err (%)", "log"))):
        ax.set_xticks(range(len(levels)), labels)
        ax.set(xlabel=f"{kind} ({unit})", ylabel=label, yscale=scale)
    axes[0].set_title(f"{kind}: translation RMSE per frame")
    axes[1].set_title(f"{kind}: drift over the devkit's segments")
    axes[1].legend(fontsize=7, ncol=2)
    axes[0].figure.tight_layout()
    return axes[0].figure
