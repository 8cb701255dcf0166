"""PointNet baseline (Qi et al. 2017) without the input T-Net, on the two point sets.

Section III-B: the T-Net "alters the translation that we need to accurately
predict", so it is removed; the rest is PointNet's classification network:
a shared per-point MLP 3-64-64-64-128-1024 (1x1 convs, each with batch norm
and ReLU, as PointNet has it; the feature T-Net is dropped too, since it is
the same kind of alignment), a max pool over the points of each scan, and
FC 512-256 (BN, ReLU, dropout 0.3 = PointNet's keep ratio 0.7) to the output.
The output layer starts at zero (``zero_output``), so training starts from the zero
motion. The two scans go through the same MLP (shared weights: a point is a point in
either scan) and their 1024-d global features are concatenated, so the head
sees 2048 numbers and regresses the 6-DoF pose instead of class scores.
``width`` scales every feature width (the MLP after its 3 inputs and the FC layers); the
number of points n is the encoding's (``encoding.pointnet_points``). Input ``(2, n, 3)``, any n at run time (the max pool makes n free).
"""

from __future__ import annotations

import torch
from torch import nn

from pco.models.base import ModelError, PoseModel, scaled, zero_output

MLP = (3, 64, 64, 64, 128, 1024)  # PointNet's shared MLP widths


def _fc_bn(c_in: int, c_out: int) -> list[nn.Module]:
    return [nn.Linear(c_in, c_out), nn.BatchNorm1d(c_out), nn.ReLU(inplace=True)]


class PointNet(PoseModel):
    """shared MLP per point -> max pool per scan -> [g_t, g_t+1] -> FC 512-256-6."""

    def __init__(self, input_shape, dropout: float = 0.3, width: float = 1.0):
        shape = tuple(int(s) for s in input_shape)
        if len(shape) != 3 or shape[0] != 2 or shape[2] != 3:
            raise ModelError(f"PointNet takes two point sets (2, n, 3), got {shape}")
        super().__init__(shape)
        widths = [MLP[0]] + [scaled(c, width) for c in MLP[1:]]
        layers = []
        for c_in, c_out in zip(widths[:-1], widths[1:]):
            layers += [nn.Conv1d(c_in, c_out, 1), nn.BatchNorm1d(c_out), nn.ReLU(inplace=True)]
        self.mlp = nn.Sequential(*layers)
        self.features = widths[-1]  # per scan, after the max pool
        fc1, fc2 = scaled(512, width), scaled(256, width)
        self.head = nn.Sequential(*_fc_bn(2 * self.features, fc1), *_fc_bn(fc1, fc2),
                                  nn.Dropout(dropout), zero_output(nn.Linear(fc2, 6)))

    def check_input(self, x: torch.Tensor) -> None:
        if x.dim() != 4 or x.shape[1] != 2 or x.shape[3] != 3:
            raise ModelError(f"PointNet takes (B, 2, n, 3), got {tuple(x.shape)}")

    def head_outputs(self, x: torch.Tensor) -> torch.Tensor:
        b, _, n, _ = x.shape
        per_point = self.mlp(x.reshape(b * 2, n, 3).transpose(1, 2))  # (2B, 1024, n)
        global_features = per_point.amax(dim=2).reshape(b, 2 * self.features)
        return self.head(global_features).unsqueeze(0)
