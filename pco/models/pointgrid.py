"""PointGrid baseline (Le and Duan 2018): a 3-D CNN on the PointGrid encoding of both scans.

The PointGrid encoding (``pco.encodings.pointgrid``) keeps K points per
voxel as their offsets plus an occupancy channel, ``C = 3K + 1`` channels on an
``X x Y x Z`` grid; the two scans are stacked on the channel axis,
``(2C, X, Y, Z)``. PointGrid's network is a stack of 3-D convs with batch norm
and ReLU that halves the grid, then fully connected layers; here it regresses
the 6-DoF pose. Choices that are ours (the paper names only the method):
four conv3d layers 2C-32-64-128-256 (3x3x3, the last three stride 2, instead
of pooling, which keeps it one layer type), FC 512 with dropout 0.5, FC 6.
``width`` scales the conv channels and the FC layer; the output layer starts at zero
(``zero_output``). The flatten size follows
from the grid (256 x 8 x 8 x 2 = 32,768 at
64x64x16, 1,024 at the tiny 16x16x4).
"""

from __future__ import annotations

import torch
from torch import nn

from pco.models.base import ModelError, PoseModel, conv_output_size, scaled, zero_output

CONV3D = ((32, 1), (64, 2), (128, 2), (256, 2))  # (channels, stride), 3x3x3 kernels


class PointGrid(PoseModel):
    """conv3d-BN-ReLU x4 on (2C, X, Y, Z) -> FC 512 -> FC 6."""

    def __init__(self, input_shape, dropout: float = 0.5, width: float = 1.0):
        shape = tuple(int(s) for s in input_shape)
        if len(shape) != 4 or shape[0] % 2 or (shape[0] // 2 - 1) % 3:
            raise ModelError(f"PointGrid takes two stacked grids (2C, X, Y, Z) with C = 3K + 1, "
                             f"got {shape}")
        super().__init__(shape)
        layers, c_in = [], shape[0]
        for c_out, stride in CONV3D:
            c_out = scaled(c_out, width)
            layers += [nn.Conv3d(c_in, c_out, 3, stride, 1, bias=False), nn.BatchNorm3d(c_out),
                       nn.ReLU(inplace=True)]
            c_in = c_out
        self.convs = nn.Sequential(*layers)
        spatial = conv_output_size(self.convs, shape[1:])
        flat = c_in * spatial[0] * spatial[1] * spatial[2]
        fc = scaled(512, width)
        self.head = nn.Sequential(nn.Flatten(), nn.Linear(flat, fc), nn.ReLU(inplace=True),
                                  nn.Dropout(dropout), zero_output(nn.Linear(fc, 6)))

    def head_outputs(self, x: torch.Tensor) -> torch.Tensor:
        return self.head(self.convs(x)).unsqueeze(0)
