"""DeepVO baseline (Wang et al. 2017): FlowNetS conv encoder + 2-layer LSTM, 6-DoF per step.

DeepVO stacks two consecutive images, extracts features with FlowNetS's
contracting part, and feeds the flattened conv6 features of every step of a
sequence to a two-layer LSTM of 1000 hidden units, regressing one 6-DoF pose
per step. Here the images are the panoramic depth pair, replicated to 6
channels exactly as DeepPCO's FlowNet sub-network does, so
``load_flownet_weights`` initialises it too. Input ``(B, T, 2, H, W)``
(a window of T consecutive pairs, ``PairDataset(window=T)``), output
``(B, T, 6)``; ``heads=True`` gives ``(1, B, T, 6)``. Any T works: the
window length used at build time is only the default shape.

``width`` scales FlowNetS's filters and the LSTM's hidden units alike.

Choices that are ours: dropout 0.5 between the LSTM layers and on its output
(DeepVO uses dropout but gives no rate), and no pooling before the LSTM (as in
DeepVO), which makes its input 4,096 wide at 16x256 and 29,696 at 64x1800
(the LSTM then holds most of the model's weights; DeepVO's own, on 1280x384
KITTI images, is larger still).
"""

from __future__ import annotations

import torch
from torch import nn

from pco.models.base import ModelError, PoseModel, conv_output_size, scaled
from pco.models.deeppco import FlowNetSubNet
from pco.models.flownet import FlowNetSEncoder

HIDDEN = 1000  # DeepVO's LSTM width


class DeepVO(PoseModel):
    """FlowNetS features of every pair -> LSTM(2 layers) -> FC 6, one pose per step."""

    def __init__(self, input_shape, hidden: int = HIDDEN, dropout: float = 0.5,
                 width: float = 1.0):
        shape = tuple(int(s) for s in input_shape)
        if len(shape) != 4 or shape[1] != 2:
            raise ModelError(f"DeepVO takes a window of pairs (T, 2, H, W), got {shape}")
        super().__init__(shape)
        self.encoder = FlowNetSEncoder(width)
        h, w = conv_output_size(self.encoder, shape[2:])
        hidden = scaled(hidden, width)
        self.lstm = nn.LSTM(self.encoder.out_channels * h * w, hidden, num_layers=2,
                            batch_first=True, dropout=dropout)
        self.dropout = nn.Dropout(dropout)
        self.fc = nn.Linear(hidden, 6)

    def check_input(self, x: torch.Tensor) -> None:
        if x.dim() != 5 or tuple(x.shape[2:]) != self.input_shape[1:]:
            dims = ", ".join(map(str, self.input_shape[1:]))
            raise ModelError(f"DeepVO was built for input (B, T, {dims}), got {tuple(x.shape)}")

    def head_outputs(self, x: torch.Tensor) -> torch.Tensor:
        b, t = x.shape[:2]
        features = self.encoder(FlowNetSubNet.replicate(x.flatten(0, 1)))
        out, _ = self.lstm(features.reshape(b, t, -1))
        return self.fc(self.dropout(out)).unsqueeze(0)
