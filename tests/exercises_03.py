"""Hand-made inputs for the checks of notebook 03's exercises (tests/test_exercises.py)."""

from __future__ import annotations

from fractions import Fraction

import torch
from torch import nn

from helpers import ExerciseCase

from pco import models
from pco.models.base import conv_leaky, scaled
from pco.models.heads import TwoBranchHead

SHAPE = (2, 8, 16)  # six stride-2 convs bring it to 1 x 1: a network built in milliseconds


def _batch():
    g = torch.Generator().manual_seed(0)
    xb = torch.rand(4, *SHAPE, generator=g)
    yb = torch.cat([torch.randn(4, 3, generator=g) * 0.5, torch.randn(4, 3, generator=g) * 0.01],
                   dim=1)
    return {"xb": xb, "yb": yb}


def _net(dropout=0.0):
    torch.manual_seed(0)
    return models.build("translation_subnet", SHAPE, dropout=dropout, width=0.125).train()


def _add_batch_norm(net, after_activation=False):
    for name, (conv, act) in list(net.convs.named_children()):
        bn = nn.BatchNorm2d(conv.out_channels)
        setattr(net.convs, name, nn.Sequential(conv, act, bn) if after_activation
                else nn.Sequential(conv, bn, act))
    return net


def _fit(net, inp, steps=30):
    """30 Adam steps on the one batch as in section 7 (at a rate for this small a network), on
    one thread: more only wait on each other here (seconds on a busy 2-core machine)."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        opt = torch.optim.Adam(net.parameters(), lr=1e-2)
        for _ in range(steps):
            opt.zero_grad()
            models.pose_loss(net(inp["xb"], heads=True), inp["yb"]).backward()
            opt.step()
    finally:
        torch.set_num_threads(threads)
    return net


def _fitted_pair(inp):
    return {"as in the paper": _fit(_net(), inp),
            "with batch norm": _fit(_add_batch_norm(_net()), inp)}


def _dropout_left_on(inp):
    # the plausible slip: both built as models.build gives them, with the head's dropout on
    return {"as in the paper": _net(dropout=0.5), "with batch norm": _add_batch_norm(_net(0.5))}


def _batch_norm_after_activation(inp):
    return {"as in the paper": _net(), "with batch norm": _add_batch_norm(_net(), True)}


# --- 03.2 and 03.3: layer lists (name, in, out, kernel, stride) ---------------------------

LAYERS = {"translation": [("conv1", 2, 32, 5, 2), ("conv2", 32, 64, 3, 2),
                          ("conv3", 64, 128, 3, 2)],
          "flownet": [("conv1", 6, 64, 7, 2), ("conv2", 64, 128, 5, 2),
                      ("conv3_1", 128, 128, 3, 1)]}


def _built(layers, width):
    specs = [(c_in if i == 0 else scaled(c_in, width), scaled(c_out, width), k, s)
             for i, (_, c_in, c_out, k, s) in enumerate(layers)]
    return nn.Sequential(*[conv_leaky(*spec) for spec in specs])


def _hooked_macs(net, shape):
    """Multiply-adds of each Conv2d in one forward pass, counted by forward hooks (FlowNet's
    first conv takes the pair replicated to 6 channels)."""
    total = []
    hooks = [m.register_forward_hook(lambda m, i, o: total.append(
        o[0].numel() * m.in_channels * m.kernel_size[0] * m.kernel_size[1]))
        for m in net.modules() if isinstance(m, nn.Conv2d)]
    with torch.no_grad():
        net(torch.zeros(1, net[0][0].in_channels, *shape[1:]))
    for h in hooks:
        h.remove()
    return sum(total)


def _width_inputs():
    return {"layers": LAYERS, "shape": (2, 16, 64), "width": 0.25}


def _macs_ratio(inp):
    return {part: _hooked_macs(_built(layers, inp["width"]), inp["shape"])
            / _hooked_macs(_built(layers, 1.0), inp["shape"])
            for part, layers in inp["layers"].items()}


def _weights_ratio(inp):
    return {part: models.n_parameters(_built(layers, inp["width"]))
            / models.n_parameters(_built(layers, 1.0)) for part, layers in inp["layers"].items()}


FLAT_LAYERS = [("conv1", 6, 16, 7, 2), ("conv2", 16, 32, 5, 2), ("conv3", 32, 64, 3, 2),
               ("conv3_1", 64, 64, 3, 1)]


def _flatten_inputs():
    return {"layers": FLAT_LAYERS, "shape": (2, 12, 50)}


def _flatten_counts(inp):
    convs = _built(inp["layers"], 1.0)
    with torch.no_grad():
        flat = convs(torch.zeros(1, inp["layers"][0][1], *inp["shape"][1:])).numel()
    head = TwoBranchHead(flat)
    fc = models.n_parameters(head.shared)
    return flat, fc, models.n_parameters(convs) + models.n_parameters(head)


def _flatten_right(inp):
    flat, fc, total = _flatten_counts(inp)
    return {"flatten": flat, "fc_share": fc / total}


def _flatten_rounded_down(inp):
    h, w = inp["shape"][1:]
    for *_, stride in inp["layers"]:
        h, w = h // stride, w // stride
    return {"flatten": inp["layers"][-1][2] * h * w, "fc_share": _flatten_right(inp)["fc_share"]}


def _branches_left_out(inp):
    # the share among the convs and the FC layer alone, the head's two branches forgotten
    convs = models.n_parameters(_built(inp["layers"], 1.0))
    flat, fc, _ = _flatten_counts(inp)
    return {"flatten": flat, "fc_share": fc / (convs + fc)}


CASES = {
    "03.1": ExerciseCase(inputs=_batch, right=_fitted_pair,
                         wrong=[_dropout_left_on, _batch_norm_after_activation],
                         prediction=lambda inp: "with batch norm"),
    "03.2": ExerciseCase(inputs=_width_inputs, right=_macs_ratio,
                         wrong=[lambda inp: {p: 1 / 16 for p in inp["layers"]}, _weights_ratio],
                         prediction=lambda inp: Fraction(1, 4)),
    "03.3": ExerciseCase(inputs=_flatten_inputs, right=_flatten_right,
                         wrong=[_flatten_rounded_down, _branches_left_out],
                         prediction=lambda inp: bool(_flatten_right(inp)["fc_share"] > 1 / 3)),
}
