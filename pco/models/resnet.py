"""ResNet18 baseline (He et al. 2016) on the 2-channel panoramic pair, 6-DoF regression.

Written in torch because torchvision cannot be installed beside torch 2.13.0
here; the architecture is torchvision's ``resnet18`` layer for layer
(7x7 stride-2 stem, BN, ReLU, 3x3 stride-2 max pool, four stages of two
BasicBlocks with 64-128-256-512 channels, 1x1 stride-2 projection shortcuts,
global average pool, one FC) with two changes that the task needs: the stem
takes 2 channels (the stacked pair) and the FC outputs the 6-DoF pose
instead of 1000 classes. ``width`` scales the base width 64 (and so every stage:
64-128-256-512 at width 1). The initialisation follows torchvision's (Kaiming
normal convs, BN weight 1 and bias 0), except that the 6-DoF output layer starts at zero
(``zero_output``, as for the other batch-norm baselines). Global average pooling makes it accept
any H x W, so unlike the other models its size does not grow with the input.
"""

from __future__ import annotations

import torch
from torch import nn

from pco.models.base import PoseModel, scaled, zero_output
from pco.models.deeppco import _check_pair_shape


class BasicBlock(nn.Module):
    """Two 3x3 conv-BN layers and the identity (or 1x1 projection) shortcut."""

    def __init__(self, c_in: int, c_out: int, stride: int = 1):
        super().__init__()
        self.conv1 = nn.Conv2d(c_in, c_out, 3, stride, 1, bias=False)
        self.bn1 = nn.BatchNorm2d(c_out)
        self.relu = nn.ReLU(inplace=True)
        self.conv2 = nn.Conv2d(c_out, c_out, 3, 1, 1, bias=False)
        self.bn2 = nn.BatchNorm2d(c_out)
        self.downsample = None
        if stride != 1 or c_in != c_out:
            self.downsample = nn.Sequential(nn.Conv2d(c_in, c_out, 1, stride, bias=False),
                                            nn.BatchNorm2d(c_out))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        identity = x if self.downsample is None else self.downsample(x)
        out = self.relu(self.bn1(self.conv1(x)))
        return self.relu(self.bn2(self.conv2(out)) + identity)


class ResNet18(PoseModel):
    """torchvision resnet18 with a 2-channel stem and a 6-DoF FC."""

    def __init__(self, input_shape, outputs: int = 6, width: float = 1.0):
        super().__init__(_check_pair_shape(input_shape))
        base = scaled(64, width)
        self.conv1 = nn.Conv2d(2, base, 7, 2, 3, bias=False)
        self.bn1 = nn.BatchNorm2d(base)
        self.relu = nn.ReLU(inplace=True)
        self.maxpool = nn.MaxPool2d(3, 2, 1)
        stages, c_in = [], base
        for i, c_out in enumerate((base, 2 * base, 4 * base, 8 * base)):
            stride = 1 if i == 0 else 2
            stages.append(nn.Sequential(BasicBlock(c_in, c_out, stride), BasicBlock(c_out, c_out)))
            c_in = c_out
        self.layer1, self.layer2, self.layer3, self.layer4 = stages
        self.avgpool = nn.AdaptiveAvgPool2d(1)
        self.fc = zero_output(nn.Linear(c_in, outputs))
        for m in self.modules():
            if isinstance(m, nn.Conv2d):
                nn.init.kaiming_normal_(m.weight, mode="fan_out", nonlinearity="relu")
            elif isinstance(m, nn.BatchNorm2d):
                nn.init.ones_(m.weight)
                nn.init.zeros_(m.bias)

    def head_outputs(self, x: torch.Tensor) -> torch.Tensor:
        x = self.maxpool(self.relu(self.bn1(self.conv1(x))))
        x = self.layer4(self.layer3(self.layer2(self.layer1(x))))
        return self.fc(torch.flatten(self.avgpool(x), 1)).unsqueeze(0)
