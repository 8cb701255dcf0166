"""Figures for the notebooks: matplotlib plots, pyvista scenes, ipywidgets explorers.

Plotting boilerplate lives here so that the notebooks keep only what they teach
(Labbe's ``kf_book`` keeps its plotting helpers the same way). Every function
returns its figure or plotter so a notebook can restyle it or save it. One module
per thing drawn; every name is also ``pco.viz.<name>``:

- ``frames``: a scan from above and in 3-D, coordinate frames, the KITTI folder (01)
- ``trajectories``: top views of trajectories and their along/cross-track errors, per-frame
  errors, drift vs length (01, 05)
- ``encodings``: the 2-D encodings on their own axes (``Panel``), PointGrid in 3-D (02)
- ``explorer``: the interactive encoding explorer (02)
- ``models``: a network's layers and shapes (03), its training curves (04)
- ``studies``: the seeds' spread (06), the learned prior (07), corruption curves (08)
- ``curve``: the learning curve and what the validation tails see (09)
"""

from __future__ import annotations

from pco.viz.curve import plot_curve, plot_tails
from pco.viz.encodings import (AZIMUTH_LABELS, Panel, depth_ticks, draw_panel, front_view_panel,
                               panoramic_panel, plot_encodings, pointgrid_plotter, top_view_panel)
from pco.viz.explorer import EncodingExplorer, encoding_explorer
from pco.viz.frames import cloud_plotter, folder_tree, plot_birds_eye, plot_frames
from pco.viz.models import plot_architecture, plot_history
from pco.viz.studies import (METHOD_STYLE, plot_corruption_curves, plot_error_vs_skip,
                             plot_prior_trajectories, plot_seed_spread)
from pco.viz.trajectories import (along_cross_errors, plot_drive, plot_error_vs_length,
                                  plot_per_frame_errors, plot_trajectories)

__all__ = [
    "cloud_plotter", "folder_tree", "plot_birds_eye", "plot_frames", "plot_error_vs_length",
    "plot_per_frame_errors", "plot_trajectories", "along_cross_errors", "plot_drive",
    "AZIMUTH_LABELS", "Panel", "depth_ticks",
    "draw_panel", "front_view_panel", "panoramic_panel", "plot_encodings", "pointgrid_plotter",
    "top_view_panel", "EncodingExplorer", "encoding_explorer", "plot_architecture",
    "plot_history", "METHOD_STYLE", "plot_corruption_curves", "plot_error_vs_skip",
    "plot_prior_trajectories", "plot_seed_spread", "plot_curve", "plot_tails",
]
