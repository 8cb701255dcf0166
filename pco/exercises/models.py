"""The exercises of notebook 03-models: each judge computes what is right from the inputs the
notebook passes it (see ``pco.exercises``).

* 03.1 measures the student's two fitted networks on the notebook's batch itself;
* 03.2 and 03.3 count multiply-adds, feature-map sizes and weights from the layer lists
  ``(name, in, out, kernel, stride)`` with the conv formula, without building a network.
"""

from __future__ import annotations

import copy
from fractions import Fraction

import numpy as np

from pco.exercises import close as _close
from pco.exercises import dict_hint, exercise
from pco.exercises import number as _number

#: 03.1's two networks, as the answer names them
PLAIN, WITH_BN = "as in the paper", "with batch norm"


def _conv_out(n: int, kernel: int, stride: int) -> int:
    """Output length of a conv with padding (kernel - 1) // 2 (``pco.models.base.conv_leaky``)."""
    return (n + 2 * ((kernel - 1) // 2) - kernel) // stride + 1


def _scaled_layers(layers, width: float) -> list[tuple]:
    """``layers`` at ``width``: every channel count scaled but the first layer's inputs."""
    from pco.models.base import scaled

    return [(name, c_in if i == 0 else scaled(c_in, width), scaled(c_out, width), k, s)
            for i, (name, c_in, c_out, k, s) in enumerate(layers)]


def _multiply_adds(layers, spatial) -> list[int]:
    """Multiply-adds of each conv in one forward pass of one sample of size ``spatial``."""
    h, w = spatial
    out = []
    for _, c_in, c_out, k, s in layers:
        h, w = _conv_out(h, k, s), _conv_out(w, k, s)
        out.append(h * w * c_out * c_in * k * k)
    return out


# --- 03.1: batch norm, and one batch fitted ----------------------------------------------


def _fit_losses(net, xb, yb) -> tuple[float, float, float]:
    """Eq. (6) of ``net`` on the batch in train mode (batch statistics) and in eval mode
    (running statistics), measured on a copy so that the student's network is left as it is,
    and of the zero prediction from as many heads: what a fitted network must be well below."""
    import torch

    from pco.models import pose_loss

    net, threads = copy.deepcopy(net), torch.get_num_threads()
    torch.set_num_threads(1)  # two passes of one batch: more threads only wait on each other
    try:
        with torch.no_grad():
            train = pose_loss(net.train()(xb, heads=True), yb).item()
            out = net.eval()(xb, heads=True)
            evaluated = pose_loss(out, yb).item()
            zero = pose_loss(torch.zeros_like(out), yb).item()
    finally:
        torch.set_num_threads(threads)
    return train, evaluated, zero


def _layer_kinds(net) -> list[list[str]]:
    """The module kinds inside each layer of ``net.convs``, in order ("conv", "bn", "act")."""
    from torch import nn

    kinds = []
    for layer in net.convs.children():
        row = []
        for m in layer.modules():
            if isinstance(m, nn.Conv2d):
                row.append("conv")
            elif isinstance(m, nn.BatchNorm2d):
                row.append("bn")
            elif isinstance(m, nn.LeakyReLU):
                row.append("act")
        kinds.append(row)
    return kinds


#: the last measurement (its answer and batch, held so that their ids stay theirs): the judge,
#: then its why and its prediction, read one answer in one check, so it is measured once
_MEASURED: list = []


def _batch_norm_measured(answer, xb, yb) -> tuple[str | None, dict]:
    if _MEASURED and all(a is b for a, b in zip(_MEASURED[0], (answer, xb, yb))):
        return _MEASURED[1]
    result = _measure_batch_norm(answer, xb, yb)
    _MEASURED[:] = [(answer, xb, yb), result]
    return result


def _measure_batch_norm(answer, xb, yb) -> tuple[str | None, dict]:
    from torch import nn

    if not isinstance(answer, dict) or set(answer) != {PLAIN, WITH_BN}:
        return (f"answer is a dict of the two fitted networks, keys {PLAIN!r} and {WITH_BN!r}, "
                f"got {type(answer).__name__}"
                + (f" with keys {sorted(answer)}" if isinstance(answer, dict) else "")), {}
    for label, net in answer.items():
        if not isinstance(net, nn.Module) or not isinstance(getattr(net, "convs", None),
                                                            nn.Module):
            return (f"answer[{label!r}] is the Translation Sub-Network itself (an nn.Module "
                    "with .convs, built by models.build('translation_subnet', ...)), not "
                    f"a {type(net).__name__}"), {}
    plain, bn = (_layer_kinds(answer[k]) for k in (PLAIN, WITH_BN))
    if any("bn" in row for row in plain):
        return f"answer[{PLAIN!r}] has batch norm: it is the network without it", {}
    if not bn or any(row != ["conv", "bn", "act"] for row in bn):
        if bn and all(row == ["conv", "act", "bn"] for row in bn):
            return ("the batch norm comes after the Leaky ReLU: put it between every conv and "
                    "its activation (conv -> BatchNorm2d -> Leaky ReLU)"), {}
        return (f"answer[{WITH_BN!r}]: every layer of net.convs must be conv -> BatchNorm2d -> "
                f"Leaky ReLU; its layers are {[' -> '.join(r) for r in bn]}"), {}
    try:
        losses = {k: _fit_losses(net, xb, yb) for k, net in answer.items()}
    except Exception as err:  # a network built for another input shape
        return f"the networks cannot be run on the notebook's batch xb: {err}", {}
    return None, losses


def _changes(losses) -> str:
    moved = [k for k, (a, b, _) in losses.items() if abs(b - a) > 1e-6 * max(abs(a), 1e-12)]
    return moved[0] if len(moved) == 1 else ("both" if moved else "neither")


def _batch_norm_why(answer, xb, yb) -> str:
    _, losses = _batch_norm_measured(answer, xb, yb)
    (p_train, p_eval, _), (b_train, b_eval, _) = losses[PLAIN], losses[WITH_BN]
    faster = "lower" if b_train < p_train else "higher"
    return (f"Measured on the batch: with batch norm the fitted loss is {b_train:.4g} in train "
            f"mode ({faster} than the {p_train:.4g} without it) and {b_eval:.4g} in eval mode "
            f"({b_eval / b_train:.2f}x): the running statistics are not the batch's. Without "
            f"batch norm and with dropout off the two modes are one function ({p_eval:.4g}).")


@exercise("03.1", "batch norm, and one batch fitted", why=_batch_norm_why,
          predicted=lambda answer, xb, yb: _changes(_batch_norm_measured(answer, xb, yb)[1]))
def batch_norm_fit(answer, xb, yb):
    """Right: the two Translation Sub-Networks, without and with BatchNorm2d between every conv
    and its Leaky ReLU (the layers Section IV-A leaves out), each fitted to the batch (xb, yb)
    with dropout off: the one without batch norm gives exactly the same loss in train and in
    eval mode, and both fit the batch below half the loss of the zero prediction."""
    _MEASURED.clear()  # measured afresh at every check: the networks may have been fitted since
    hint, losses = _batch_norm_measured(answer, xb, yb)
    if hint:
        return hint
    p_train, p_eval, _ = losses[PLAIN]
    if p_train != p_eval:
        return (f"without batch norm the loss differs between train mode ({p_train:.4g}) and "
                f"eval mode ({p_eval:.4g}): dropout is still on; build both networks with "
                "dropout=0.0, as section 7 does")
    for label, (train, _, floor) in losses.items():
        if not train < floor / 2:
            return (f"answer[{label!r}] is not fitted: its train-mode loss on the batch is "
                    f"{train:.4g}, not below half the zero prediction's {floor:.4g}; run the "
                    "Adam steps of section 7 on (xb, yb)")
    return None


# --- 03.2: width 0.25 against width 1 ----------------------------------------------------


def _width_ratios(layers, shape, width) -> dict:
    """Per sub-network: (multiply-adds ratio, conv-weights ratio) of ``width`` to width 1."""
    out = {}
    for part, specs in layers.items():
        full, thin = list(specs), _scaled_layers(specs, width)
        macs = sum(_multiply_adds(thin, shape[1:])) / sum(_multiply_adds(full, shape[1:]))
        weights = (sum(o * i * k * k + o for _, i, o, k, _ in thin)
                   / sum(o * i * k * k + o for _, i, o, k, _ in full))
        out[part] = (macs, weights)
    return out


def _width_why(answer, layers, shape, width) -> str:
    ratios = _width_ratios(layers, shape, width)
    naive = width ** 2
    parts = "; ".join(f"{p}: {m:.4f} of the multiply-adds, {w:.4f} of the conv weights "
                      f"({m / naive:.2f}x and {w / naive:.2f}x the {naive:g} of the square rule)"
                      for p, (m, w) in ratios.items())
    return (f"{parts}. A conv costs output pixels x inputs x outputs x kernel area: both channel "
            f"counts shrink, {naive:g} a layer, but each first conv keeps its inputs (the "
            f"pair's channels) and loses only its outputs ({width:g}); it works on the largest "
            "map, so the total lands above the square rule.")


def _first_conv_ratio(answer, layers, shape, width) -> Fraction:
    """conv1's multiply-adds at ``width`` over width 1: its outputs shrink, not its inputs."""
    name, c_in, c_out, k, s = next(iter(layers.values()))[0]
    return Fraction(_scaled_layers([(name, c_in, c_out, k, s)], width)[0][2], c_out)


@exercise("03.2", "width 0.25 against width 1", why=_width_why, predicted=_first_conv_ratio)
def width_cost(answer, layers, shape, width):
    """Right: for each sub-network, its convs' multiply-adds in one forward pass of one sample at
    ``width`` divided by those at width 1 (a dict part -> ratio, or a pandas Series), within
    0.1 %; counted from the layer lists ``layers`` (part -> (name, in, out, kernel, stride) at
    width 1) with padding (kernel - 1) // 2 on a sample of ``shape``."""
    ratios = _width_ratios(layers, shape, width)
    if hasattr(answer, "to_dict"):
        answer = answer.to_dict()
    if not isinstance(answer, dict) or set(answer) != set(ratios):
        return (f"answer is a dict (or Series) with one ratio per sub-network, keys "
                f"{sorted(ratios)}; got {type(answer).__name__}"
                + (f" with keys {sorted(answer)}" if isinstance(answer, dict) else ""))
    for part, (macs, weights) in ratios.items():
        got = _number(answer[part])
        if got is None:
            return f"answer[{part!r}] is a number (a ratio), got {answer[part]!r}"
        if _close(got, macs):
            continue
        if got > 1 and _close(1 / got, macs):
            return (f"answer[{part!r}] = {got:.4g} is width 1 over width {width:g}: the ratio "
                    f"asked is width {width:g}'s multiply-adds over width 1's")
        if _close(got, width ** 2, 1e-6):
            return (f"answer[{part!r}] is exactly {width ** 2:g}, the rule for a conv whose inputs "
                    "and outputs both shrink: count each conv (a forward hook), the first one "
                    "keeps its input channels")
        if _close(got, weights):
            return (f"answer[{part!r}] = {got:.4f} is the conv weights' ratio: the multiply-adds "
                    "weigh each conv by its output map (output pixels x inputs x kernel area "
                    "per output channel)")
        return (f"answer[{part!r}] = {got:.4f} is not the ratio of the convs' multiply-adds; "
                "count output pixels x input channels x kernel area for every output channel "
                "of every Conv2d, at both widths, on one sample of the profile's shape")
    return None


# --- 03.3: the flatten size at 64x1800, by hand ------------------------------------------


def _flownet_counts(layers, shape) -> tuple[int, float, int, int]:
    """(flattened features, share of the FC layer, its weights, all weights) of the FlowNet
    sub-network for ``shape`` at width 1: the encoder's convs, then the two-branch head."""
    from pco.models.heads import BRANCH, SHARED

    h, w = shape[1:]
    for _, _, _, k, s in layers:
        h, w = _conv_out(h, k, s), _conv_out(w, k, s)
    flat = layers[-1][2] * h * w
    convs = sum(o * i * k * k + o for _, i, o, k, _ in layers)
    fc = flat * SHARED + SHARED
    branches = 2 * (SHARED * BRANCH + BRANCH + BRANCH * 3 + 3)
    total = convs + fc + branches
    return flat, fc / total, fc, total


def _floor_flat(layers, shape) -> int:
    """The flatten size if every stride-2 layer rounded n / 2 down (padding left out)."""
    h, w = shape[1:]
    for _, _, _, k, s in layers:
        h, w = h // s, w // s
    return layers[-1][2] * h * w


def _flatten_why(answer, layers, shape) -> str:
    flat, share, fc, total = _flownet_counts(layers, shape)
    third = "more" if share > 1 / 3 else "less"
    return (f"With padding (kernel - 1) // 2 a stride-2 conv gives ceil(n / 2): the last map of "
            f"{layers[-1][2]} channels is {flat // layers[-1][2]:,} positions, {flat:,} features; "
            f"the first FC layer holds {fc:,} of the sub-network's {total:,} weights "
            f"({100 * share:.1f} %, {third} than a third).")


@exercise("03.3", "the flatten size at 64x1800, by hand", why=_flatten_why,
          predicted=lambda answer, layers, shape: bool(_flownet_counts(layers, shape)[1] > 1 / 3))
def flatten_size(answer, layers, shape):
    """Right: ``{"flatten": the features the head's first FC layer takes, "fc_share": that
    layer's share of the FlowNet sub-network's weights}`` at width 1 for a sample of ``shape``
    (the paper's 64x1800); the map size from the conv formula with padding (kernel - 1) // 2
    layer by layer (``layers``, FlowNetS's), the share within 0.001."""
    flat, share, _, _ = _flownet_counts(layers, shape)
    hint = dict_hint(answer, ("flatten", "fc_share"), '{"flatten": int, "fc_share": float}')
    if hint:
        return hint
    got, got_share = _number(answer["flatten"]), _number(answer["fc_share"])
    if got is None or got_share is None:
        return f"both entries are numbers, got {answer['flatten']!r} and {answer['fc_share']!r}"
    if got != flat:
        if got == _floor_flat(layers, shape):
            return (f"flatten {got:,.0f} rounds every n / 2 down: with pad = (size - 1) // 2, "
                    "floor((n + 2 pad - size) / stride) + 1 rounds an odd n up")
        return (f"flatten {got:,.0f} is not the last map's channels x rows x columns; apply "
                "the conv formula to rows and columns for each of the ten layers")
    if got_share > 1:
        return f"fc_share = {got_share:g} is a share of the weights, between 0 and 1"
    if abs(got_share - share) > 1e-3:
        return (f"fc_share = {got_share:.4f}: divide the first FC layer's weights and biases "
                "(flatten x 512 + 512) by all the weights of the FlowNet sub-network (its ten "
                "convs and the whole two-branch head), at width 1")
    return None
