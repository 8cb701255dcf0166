"""Every network of the paper behind one registry (Sections IV and V).

    model = pco.models.build("deeppco", (2, 16, 256))
    pred = model(x)                 # (B, 6): [tx, ty, tz, ex, ey, ez]
    heads = model(x, heads=True)    # (2, B, 6): translation sub-net, FlowNet sub-net
    loss = pose_loss(heads, y)      # Eq. 6, k = 100, summed over the heads

``ENCODING[name]`` says which encoding feeds a model and ``input_shape(name,
cfg.encoding)`` gives the shape of one sample, so a trainer can go from a
model name to its dataset.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from torch import nn

from pco.models.base import ModelError, PoseModel, n_parameters
from pco.models.deeppco import DeepPCO, FlowNetSubNet, TranslationSubNet, translation_layers
from pco.models.deepvo import DeepVO
from pco.models.flownet import (FROM_SCRATCH, FlowNetSEncoder, FlowNetWeightsError, LoadReport,
                                file_sha256, load_flownet_weights, weights_line)
from pco.models.loss import pose_loss, pose_loss_terms
from pco.models.pointgrid import PointGrid
from pco.models.pointnet import PointNet
from pco.models.resnet import ResNet18
from pco.models.two_stream import TwoStream


def _single_branch(input_shape, **options):
    return DeepPCO(input_shape, head="single_branch", **options)


#: name -> (constructor, the options it takes)
_REGISTRY: dict[str, tuple[Callable[..., PoseModel], tuple[str, ...]]] = {
    "deeppco": (DeepPCO, ("dropout", "head", "width", "translation")),
    "translation_subnet": (TranslationSubNet, ("dropout", "head", "width", "translation")),
    "flownet_subnet": (FlowNetSubNet, ("dropout", "head", "width")),           # Table II
    "deeppco_single_branch": (_single_branch, ("dropout", "width", "translation")),  # Table III
    # beyond the paper: DeepPCO trained on corrupted scans too (pco.config.profile.MODEL_TRAINING)
    "deeppco_augmented": (DeepPCO, ("dropout", "head", "width", "translation")),
    "two_stream": (TwoStream, ("dropout", "width")),                   # the baselines, Table I
    "resnet18": (ResNet18, ("width",)),
    "deepvo": (DeepVO, ("dropout", "hidden", "width")),
    "pointnet": (PointNet, ("dropout", "width")),
    "pointgrid": (PointGrid, ("dropout", "width")),
}

ENCODING = {name: "panoramic" for name in _REGISTRY}
ENCODING.update(pointnet="pointnet", pointgrid="pointgrid")

DEEPVO_WINDOW = 4  # pairs per DeepVO training sequence, when none is given


def names() -> list[str]:
    """The registered model names, in the paper's order (DeepPCO, ablations, baselines)."""
    return list(_REGISTRY)


def input_shape(name: str, encoding, window: int = DEEPVO_WINDOW) -> tuple[int, ...]:
    """One sample's input shape for model ``name`` from an ``EncodingConfig``."""
    kind = ENCODING.get(name)
    if kind is None:
        raise ModelError(f"model '{name}' unknown (known: {', '.join(names())})")
    if kind == "pointnet":
        return (2, encoding.pointnet_points, 3)
    if kind == "pointgrid":
        return (2 * (3 * encoding.grid_points + 1), *encoding.grid_size)  # C = 3K + 1 per scan
    pair = (2, encoding.height, encoding.width)
    return (window, *pair) if name == "deepvo" else pair


def build(name: str, input_shape: Sequence[int], flownet_weights: str | None = None,
          **options) -> nn.Module:
    """Model ``name`` for one sample of shape ``input_shape`` (no batch axis).

    ``options``: ``dropout`` (FC heads), ``head`` ("two_branch"/"single_branch"),
    ``hidden`` (DeepVO's LSTM), ``width`` (every channel count times this, ``model.width``),
    ``translation`` (the Translation Sub-Network's layer list, ``model.translation``).
    ``flownet_weights``: a FlowNetS checkpoint loaded
    into the model's FlowNet encoder (DeepPCO, its FlowNet sub-network, DeepVO).
    """
    if name not in _REGISTRY:
        raise ModelError(f"model '{name}' unknown (known: {', '.join(names())})")
    make, allowed = _REGISTRY[name]
    unknown = sorted(set(options) - set(allowed))
    if unknown:
        raise ModelError(f"model '{name}' takes no option {', '.join(unknown)} "
                         f"(it takes: {', '.join(allowed) or 'none'})")
    model = make(tuple(input_shape), **options)
    if flownet_weights:
        load_flownet_weights(model, flownet_weights)
    return model



#: the constructors whose network holds the FlowNetS encoder (pretrained weights go there)
_WITH_FLOWNET = (DeepPCO, FlowNetSubNet, DeepVO, _single_branch)


def holds_flownet(name: str) -> bool:
    """Whether model ``name`` has the FlowNetS encoder that pretrained weights go into."""
    if name not in _REGISTRY:
        raise ModelError(f"model '{name}' unknown (known: {', '.join(names())})")
    return _REGISTRY[name][0] in _WITH_FLOWNET


def flownet_start(name: str, weights: str | None) -> str | None:
    """What model ``name``'s FlowNetS starts from with ``weights`` (``weights_line``), in
    one line; None for a model without FlowNetS."""
    return weights_line(weights) if holds_flownet(name) else None


__all__ = [
    "DeepPCO", "DeepVO", "ENCODING", "FlowNetSEncoder", "FlowNetSubNet", "FlowNetWeightsError",
    "LoadReport", "ModelError", "PointGrid", "PointNet", "PoseModel", "ResNet18",
    "TranslationSubNet", "TwoStream", "build", "flownet_start", "holds_flownet", "input_shape",
    "load_flownet_weights", "weights_line",
    "n_parameters", "names", "pose_loss", "pose_loss_terms", "translation_layers",
]
