"""DeepPCO (Wang et al. 2019, Section IV): two parallel sub-networks on a panoramic pair.

Both sub-networks see the same input, two consecutive panoramic depth images
stacked as 2 channels ``(2, H, W)`` in [0, 1], and each is trained on the full
6-DoF target (Section IV-A, after Grimes et al.). At inference DeepPCO takes
the translation of the Translation Sub-Network and the orientation of the
FlowNet Orientation Sub-Network (Fig. 2):

    v = [p, q] = [translation_subnet(x)[:3], flownet_subnet(x)[3:]]      (Eq. 5)

**FlowNet Orientation Sub-Network**: the FlowNetS encoder exactly
(``pco.models.flownet``) on 6 channels, made by "replicating [each depth
image] twice" (``[a, a, a, b, b, b]``, so FlowNet's first layer sees an
RGB-like pair and pretrained weights apply), then the two-branch head.

**Translation Sub-Network**: "fully convolutional layers" with Leaky ReLU 0.1
after each, no batch norm, no max pooling (Section IV-A). The paper shows its
channel counts only in Fig. 2, so these choices are ours:

==========  ==========  ======  ======  ========================================
layer       channels    kernel  stride  why
==========  ==========  ======  ======  ========================================
conv1       2 -> 32     5       2       a wide first kernel, like FlowNet's, but
                                        2 input channels need fewer filters
conv2       32 -> 64    3       2
conv3       64 -> 128   3       2       channels double as the map halves, so
conv4       128 -> 256  3       2       each layer costs about the same
conv5       256 -> 512  3       2
conv6       512 -> 256  3       2       a sixth stride-2 layer and fewer channels
                                        keep the flatten small: 256 x 1 x 29 =
                                        7,424 at 64x1800, 1,024 at 16x256
==========  ==========  ======  ======  ========================================

``width`` (``model.width``) scales every channel count above but the 2 inputs, as it
scales FlowNetS's: the same layers with fewer filters.

``translation`` (``model.translation``) picks the layer list: ``"strided"``, the table
above (the default, and the paper profile's), or ``"flownets"``, FlowNetS's ten encoder
layers (conv1 ... conv6_1, ``pco.models.flownet.FLOWNETS_LAYERS``) on the 2-channel pair:
also fully convolutional with Leaky ReLU, no batch norm and no pooling, so a reading of
Section IV-A as fair as the table's; it costs about as much as the FlowNet sub-network.
``"flownets_strided"`` keeps only its six stride-2 layers (conv1 ... conv6), at a sixth less
of DeepPCO's step: held out whole from training, drives 08 and 09 chose it for quick
(docs/recipe.md, "DeepPCO's recipe on the held-out drives 08 and 09").

Strides instead of pooling, because the paper found max pooling hurts; six
stride-2 layers, like FlowNetS's six, so both sub-networks end on the same
map size. The whole sub-network costs about a tenth of FlowNetS (0.6 vs
7.1 GMAC at 64x1800), so it stays cheap enough for the CPU quick profile.
"""

from __future__ import annotations

from collections import OrderedDict

import torch
from torch import nn

from pco.models.base import ModelError, PoseModel, conv_leaky, conv_output_size, scaled
from pco.models.flownet import FLOWNETS_LAYERS, FlowNetSEncoder
from pco.models.heads import make_head

#: (in, out, kernel, stride) of the Translation Sub-Network's convs (see the table above)
TRANSLATION_LAYERS = ((2, 32, 5, 2), (32, 64, 3, 2), (64, 128, 3, 2), (128, 256, 3, 2),
                      (256, 512, 3, 2), (512, 256, 3, 2))
#: ``model.translation`` -> the Translation Sub-Network's (name, in, out, kernel, stride)
TRANSLATION_DESIGNS = {
    "strided": tuple((f"conv{i + 1}", *spec) for i, spec in enumerate(TRANSLATION_LAYERS)),
    "flownets": tuple((name, 2 if name == "conv1" else c_in, c_out, k, s)
                      for name, c_in, c_out, k, s in FLOWNETS_LAYERS),
}
#: FlowNetS's six stride-2 layers alone (its kernels and widths): a sixth less DeepPCO per step
TRANSLATION_DESIGNS["flownets_strided"] = tuple(
    spec for spec in TRANSLATION_DESIGNS["flownets"] if spec[4] == 2)


def translation_layers(translation: str = "strided", width: float = 1.0) -> list[tuple]:
    """The Translation Sub-Network's convs, (name, in, out, kernel, stride) each, for the layer
    list ``translation`` (``model.translation``) at ``width`` (``model.width``): every channel
    count scaled but the pair's 2 inputs, as ``TranslationSubNet`` builds them."""
    if translation not in TRANSLATION_DESIGNS:
        raise ModelError(f"translation '{translation}': expected one of "
                         f"{', '.join(TRANSLATION_DESIGNS)}")
    return [(name, c_in if i == 0 else scaled(c_in, width), scaled(c_out, width), k, s)
            for i, (name, c_in, c_out, k, s) in enumerate(TRANSLATION_DESIGNS[translation])]


def _check_pair_shape(input_shape) -> tuple[int, int, int]:
    shape = tuple(int(s) for s in input_shape)
    if len(shape) != 3 or shape[0] != 2 or min(shape) < 1:
        raise ModelError(f"a panoramic pair is (2, H, W), got input_shape {shape}")
    return shape


class TranslationSubNet(PoseModel):
    """Fully convolutional trunk + two-branch head, 6-DoF output (Table II: alone)."""

    def __init__(self, input_shape, head: str = "two_branch", dropout: float = 0.5,
                 width: float = 1.0, translation: str = "strided"):
        super().__init__(_check_pair_shape(input_shape))
        layers = translation_layers(translation, width)
        self.convs = nn.Sequential(OrderedDict(
            (name, conv_leaky(*spec)) for name, *spec in layers))
        h, w = conv_output_size(self.convs, self.input_shape[1:])
        self.head = make_head(head, layers[-1][2] * h * w, dropout)

    def head_outputs(self, x: torch.Tensor) -> torch.Tensor:
        return self.head(self.convs(x)).unsqueeze(0)


class FlowNetSubNet(PoseModel):
    """FlowNetS encoder on the pair replicated to 6 channels + two-branch head, 6-DoF output."""

    def __init__(self, input_shape, head: str = "two_branch", dropout: float = 0.5,
                 width: float = 1.0):
        super().__init__(_check_pair_shape(input_shape))
        self.encoder = FlowNetSEncoder(width)
        h, w = conv_output_size(self.encoder, self.input_shape[1:])
        self.head = make_head(head, self.encoder.out_channels * h * w, dropout)

    @staticmethod
    def replicate(x: torch.Tensor) -> torch.Tensor:
        """(B, 2, H, W) -> (B, 6, H, W) = [a, a, a, b, b, b]: each image as a grey 'RGB'."""
        return x.repeat_interleave(3, dim=1)

    def head_outputs(self, x: torch.Tensor) -> torch.Tensor:
        return self.head(self.encoder(self.replicate(x))).unsqueeze(0)


class DeepPCO(PoseModel):
    """The parallel network: heads (2, B, 6); output [translation[:3], flownet[3:]]."""

    n_heads = 2

    def __init__(self, input_shape, head: str = "two_branch", dropout: float = 0.5,
                 width: float = 1.0, translation: str = "strided"):
        super().__init__(_check_pair_shape(input_shape))
        self.translation = TranslationSubNet(input_shape, head, dropout, width, translation)
        self.flownet = FlowNetSubNet(input_shape, head, dropout, width)

    def head_outputs(self, x: torch.Tensor) -> torch.Tensor:
        return torch.cat([self.translation.head_outputs(x), self.flownet.head_outputs(x)], 0)

    def combine(self, heads: torch.Tensor) -> torch.Tensor:
        # translation from the Translation Sub-Network, orientation from FlowNet (Fig. 2)
        return torch.cat([heads[0, :, :3], heads[1, :, 3:]], dim=1)
