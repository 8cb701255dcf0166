"""Fully connected pose heads: the two-branch head of Nicolai et al. (2016) and its ablation.

DeepPCO "has the same fully connected layers settings as in [Nicolai et al.],
which consists of two branches jointly trained by 6-DOF ground truth"
(Section IV-A): a shared layer on the flattened conv features, then one branch
regressing translation (x, y, z) and one regressing orientation (Euler angles),
with dropout against over-fitting. The paper gives the layer widths only in
its Fig. 2, so the choices here are ours:

* shared FC 512: one layer wide enough for the 4,096 (16x256) to 29,696
  (64x1800) flattened FlowNetS features, small enough (notebook 03 counts its
  weights) to train at batch 8 on a laptop; no pooling before it, because the paper
  uses none (position in the panorama is what encodes heading);
* each branch FC 128 then FC 3: the two branches are the point of the design
  (Table III), a narrow hidden layer keeps them cheap;
* Leaky ReLU 0.1 after every hidden layer, like the convs (Section IV-A);
* dropout ``p`` after every hidden layer: 0.5 when a model is built alone, ``cfg.train.dropout``
  (0.2) in training, because 0.5 kept the Translation Sub-Network at the zero prediction for
  2,400 steps on the quick profile (measured); the paper gives no rate.

The single-branch head of Table III keeps exactly these layers but one branch,
ending in FC 6 (translation and orientation jointly).
"""

from __future__ import annotations

import torch
from torch import nn

from pco.models.base import ModelError, leaky

SHARED = 512  # width of the shared FC layer
BRANCH = 128  # width of each branch's hidden layer


def _branch(c_in: int, c_out: int, dropout: float) -> nn.Sequential:
    return nn.Sequential(nn.Linear(c_in, BRANCH), leaky(), nn.Dropout(dropout),
                         nn.Linear(BRANCH, c_out))


class TwoBranchHead(nn.Module):
    """flatten -> FC 512 -> {FC 128 -> FC 3 (translation), FC 128 -> FC 3 (orientation)}."""

    def __init__(self, in_features: int, dropout: float = 0.5):
        super().__init__()
        self.in_features = in_features
        self.shared = nn.Sequential(nn.Flatten(), nn.Linear(in_features, SHARED), leaky(),
                                    nn.Dropout(dropout))
        self.translation = _branch(SHARED, 3, dropout)
        self.orientation = _branch(SHARED, 3, dropout)

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        z = self.shared(features)
        return torch.cat([self.translation(z), self.orientation(z)], dim=1)


class SingleBranchHead(nn.Module):
    """flatten -> FC 512 -> FC 128 -> FC 6: the combined head of the Table III ablation."""

    def __init__(self, in_features: int, dropout: float = 0.5):
        super().__init__()
        self.in_features = in_features
        self.shared = nn.Sequential(nn.Flatten(), nn.Linear(in_features, SHARED), leaky(),
                                    nn.Dropout(dropout))
        self.pose = _branch(SHARED, 6, dropout)

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        return self.pose(self.shared(features))


HEADS = {"two_branch": TwoBranchHead, "single_branch": SingleBranchHead}


def make_head(kind: str, in_features: int, dropout: float = 0.5) -> nn.Module:
    """A head by name: ``two_branch`` (DeepPCO) or ``single_branch`` (Table III)."""
    if kind not in HEADS:
        raise ModelError(f"head '{kind}' unknown (known: {', '.join(HEADS)})")
    if not 0.0 <= dropout < 1.0:
        raise ModelError(f"dropout must be in [0, 1), got {dropout}")
    return HEADS[kind](in_features, dropout)
