"""Two-stream baseline (Nicolai et al. 2016), modified for 6-DoF as in Section V.

Nicolai et al. give each of the two consecutive depth images its own conv
stream (weights not shared), merge the two feature maps and regress the pose
with a two-branch fully connected head; DeepPCO reuses that head, so the
baseline here has exactly DeepPCO's ``TwoBranchHead``. Section V-C says the
main difference to DeepPCO is the conv part, "which we utilize more filters
for": each stream here has half the Translation Sub-Network's filters
(16-32-64-128-128-128, so the two merged streams give 256 channels, the same
flatten size as the Translation Sub-Network). Choices that are ours: the
stream layout (six stride-2 convs so 64x1800 ends at 1x29, as everywhere in
``pco.models``), Leaky ReLU 0.1, and merging by channel concatenation.
"""

from __future__ import annotations

from collections import OrderedDict

import torch
from torch import nn

from pco.models.base import PoseModel, conv_leaky, conv_output_size, scaled
from pco.models.deeppco import _check_pair_shape
from pco.models.heads import make_head

#: (in, out, kernel, stride) of one stream; the input is a single depth image
STREAM_LAYERS = ((1, 16, 5, 2), (16, 32, 3, 2), (32, 64, 3, 2), (64, 128, 3, 2),
                 (128, 128, 3, 2), (128, 128, 3, 2))


def _stream(width: float = 1.0) -> nn.Sequential:
    """One stream; ``width`` scales its filters (the single input channel stays)."""
    return nn.Sequential(OrderedDict(
        (f"conv{i + 1}", conv_leaky(c_in if i == 0 else scaled(c_in, width),
                                    scaled(c_out, width), k, s))
        for i, (c_in, c_out, k, s) in enumerate(STREAM_LAYERS)))


class TwoStream(PoseModel):
    """stream_a(scan t) || stream_b(scan t+1) -> two-branch head -> 6-DoF."""

    def __init__(self, input_shape, dropout: float = 0.5, width: float = 1.0):
        super().__init__(_check_pair_shape(input_shape))
        self.stream_a, self.stream_b = _stream(width), _stream(width)
        h, w = conv_output_size(self.stream_a, self.input_shape[1:])
        channels = self.stream_a[-1][0].out_channels
        self.head = make_head("two_branch", 2 * channels * h * w, dropout)

    def head_outputs(self, x: torch.Tensor) -> torch.Tensor:
        merged = torch.cat([self.stream_a(x[:, :1]), self.stream_b(x[:, 1:])], dim=1)
        return self.head(merged).unsqueeze(0)
