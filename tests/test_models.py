"""pco.models: every network's shapes and gradients, DeepPCO's composition, FlowNetS, loader, loss."""

from __future__ import annotations

from collections import OrderedDict

import pytest
import torch
from torch import nn

import pco.models as M
from pco.config.profile import load_config
from pco.models.base import conv_output_size

torch.set_num_threads(2)


def _batch(shape, b=2, seed=0):
    return torch.rand(b, *shape, generator=torch.Generator().manual_seed(seed))


def _model_sizes():
    """(name, profile, input shape) for every model and profile, each distinct shape once."""
    seen, cases = set(), []
    for profile in ("tiny", "quick", "paper"):
        encoding = load_config(profile).encoding
        for name in M.names():
            shape = M.input_shape(name, encoding, window=2)
            if (name, shape) not in seen:  # each distinct shape once
                seen.add((name, shape))
                cases.append(pytest.param(name, profile, shape, id=f"{name}-{profile}"))
    return cases


@pytest.mark.parametrize("name, profile, shape", _model_sizes())
def test_every_model_forward_backward_at_each_profile_size(name, profile, shape):
    # DeepVO's 1000-wide LSTM on 29,696 features (123 M weights) takes 15 s here at 64x1800;
    # a narrower LSTM runs the same code path on the same input
    options = {"hidden": 32} if (name, profile) == ("deepvo", "paper") else {}
    model = M.build(name, shape, **options)
    x = _batch(shape)  # batch 2: the batch-norm baselines need more than one sample to train
    heads = model(x, heads=True)
    steps = (shape[0],) if name == "deepvo" else ()
    assert heads.shape == (model.n_heads, 2, *steps, 6)
    assert model.n_heads == (2 if name.startswith("deeppco") else 1)
    assert model.combine(heads).shape == (2, *steps, 6)
    # a non-zero target: the batch-norm baselines' output layer starts at zero (zero_output)
    M.pose_loss(heads, torch.ones(2, *steps, 6)).backward()
    grads = [p.grad for p in model.parameters()]
    assert all(g is not None and torch.isfinite(g).all() for g in grads)
    assert sum(float(g.abs().sum()) for g in grads) > 0
    with torch.no_grad():
        assert model(x).shape == (2, *steps, 6)


def test_input_shapes_follow_the_profiles():
    tiny, paper = load_config("tiny").encoding, load_config("paper").encoding
    assert M.input_shape("deeppco", tiny) == (2, 16, 256)
    assert M.input_shape("deeppco", paper) == (2, 64, 1800)
    assert M.input_shape("deepvo", tiny, window=3) == (3, 2, 16, 256)
    assert M.input_shape("pointnet", tiny) == (2, tiny.pointnet_points, 3)
    k = tiny.grid_points
    assert M.input_shape("pointgrid", tiny) == (2 * (3 * k + 1), *tiny.grid_size)
    assert set(M.ENCODING) == set(M.names())
    assert {M.ENCODING[n] for n in M.names()} == {"panoramic", "pointnet", "pointgrid"}


def test_deeppco_at_paper_size_forward_once():
    model = M.build("deeppco", (2, 64, 1800)).eval()
    with torch.inference_mode():
        heads = model(_batch((2, 64, 1800), b=1), heads=True)
    assert heads.shape == (2, 1, 6) and torch.isfinite(heads).all()
    # six stride-2 layers end both sub-networks on a 1 x 29 map (64/64, ceil(1800/64))
    assert model.translation.head.in_features == 256 * 1 * 29
    assert model.flownet.head.in_features == 1024 * 1 * 29


def test_deeppco_output_is_translation_subnet_then_flownet_orientation():
    model = M.build("deeppco", (2, 16, 256)).eval()
    x = _batch((2, 16, 256), b=3)
    with torch.no_grad():
        t = model.translation(x)
        f = model.flownet(x)
        out = model(x)
        heads = model(x, heads=True)
    assert torch.equal(out[:, :3], t[:, :3]) and torch.equal(out[:, 3:], f[:, 3:])
    assert torch.equal(heads[0], t) and torch.equal(heads[1], f)
    assert not torch.allclose(t[:, 3:], f[:, 3:])  # the two sub-networks really differ


def test_training_deeppco_trains_each_subnetwork_as_if_alone():
    """Table II reads its sub-networks out of DeepPCO runs (pco.evaluation.experiments.SUBNETWORKS):
    exact because they share no weight and Adam steps each weight on its own gradient."""
    shape = (2, 16, 64)
    torch.manual_seed(0)
    joint = M.build("deeppco", shape, dropout=0.0)
    parts = (joint.translation, joint.flownet)
    alone = [M.build("translation_subnet", shape, dropout=0.0),
             M.build("flownet_subnet", shape, dropout=0.0)]
    for net, part in zip(alone, parts):
        net.load_state_dict(part.state_dict())
    start = {k: v.clone() for k, v in joint.state_dict().items()}
    opts = [torch.optim.Adam(m.parameters(), lr=1e-3) for m in (joint, *alone)]
    for step in range(3):
        x, y = _batch(shape, b=4, seed=step), 0.1 * torch.randn(4, 6)
        for model, opt in zip((joint, *alone), opts):
            opt.zero_grad()
            M.pose_loss(model(x, heads=True), y).backward()
            opt.step()
    for net, part in zip(alone, parts):
        for (name, a), b in zip(net.state_dict().items(), part.state_dict().values()):
            assert torch.allclose(a, b, rtol=0, atol=1e-6), name
    moved = max((v - start[k]).abs().max().item() for k, v in joint.state_dict().items())
    assert moved > 1e-3  # three steps of lr 1e-3 did change the weights


def test_flownet_subnet_replicates_each_image_three_times():
    x = _batch((2, 4, 5), b=1)
    six = M.FlowNetSubNet.replicate(x)
    assert six.shape == (1, 6, 4, 5)
    for c in range(3):
        assert torch.equal(six[0, c], x[0, 0]) and torch.equal(six[0, 3 + c], x[0, 1])


def test_flownets_encoder_layers_exactly():
    expected = [("conv1", 6, 64, 7, 2), ("conv2", 64, 128, 5, 2), ("conv3", 128, 256, 5, 2),
                ("conv3_1", 256, 256, 3, 1), ("conv4", 256, 512, 3, 2),
                ("conv4_1", 512, 512, 3, 1), ("conv5", 512, 512, 3, 2),
                ("conv5_1", 512, 512, 3, 1), ("conv6", 512, 1024, 3, 2),
                ("conv6_1", 1024, 1024, 3, 1)]
    enc = M.FlowNetSEncoder()
    got = []
    for name, block in enc.named_children():
        conv, act = block
        assert isinstance(act, nn.LeakyReLU) and act.negative_slope == 0.1 and act.inplace
        assert conv.padding == ((conv.kernel_size[0] - 1) // 2,) * 2 and conv.bias is not None
        got.append((name, conv.in_channels, conv.out_channels, conv.kernel_size[0],
                    conv.stride[0]))
    assert got == expected
    assert not any(isinstance(m, (nn.BatchNorm2d, nn.MaxPool2d))
                   for m in M.build("deeppco", (2, 16, 256)).modules())


def test_width_divides_every_flownets_channel_count_and_keeps_the_layers():
    full, quarter = M.FlowNetSEncoder(), M.FlowNetSEncoder(width=0.25)
    for (name, a), (_, b) in zip(full.named_children(), quarter.named_children()):
        ca, cb = a[0], b[0]
        assert cb.out_channels * 4 == ca.out_channels, name
        assert cb.in_channels * (1 if name == "conv1" else 4) == ca.in_channels, name
        assert (cb.kernel_size, cb.stride, cb.padding) == (ca.kernel_size, ca.stride, ca.padding)
    assert quarter.out_channels == 256
    with torch.no_grad():
        assert quarter(torch.zeros(1, 6, 16, 256)).shape == (1, 256, 1, 4)


@pytest.mark.parametrize("name", M.names())
def test_every_model_builds_at_a_quarter_width_with_fewer_weights(name):
    enc = load_config("tiny").encoding
    shape = M.input_shape(name, enc, window=2)
    full, quarter = M.build(name, shape), M.build(name, shape, width=0.25)
    assert M.n_parameters(quarter) < M.n_parameters(full) / 3
    x = torch.rand(2, *shape)
    with torch.no_grad():
        assert quarter.eval()(x).shape == full.eval()(x).shape


def test_resnet18_width_scales_its_base_width():
    model = M.build("resnet18", (2, 16, 256), width=0.25)
    blocks = [m for m in model.modules() if type(m).__name__ == "BasicBlock"]
    assert [b.conv2.out_channels for b in blocks[::2]] == [16, 32, 64, 128]


def test_pretrained_flownet_weights_load_only_at_width_one(tmp_path):
    path = tmp_path / "flownets.pth.tar"
    torch.save({"state_dict": M.FlowNetSEncoder().state_dict()}, path)
    M.load_flownet_weights(M.build("flownet_subnet", (2, 16, 64)), path, verbose=False)
    with pytest.raises(M.FlowNetWeightsError, match=r"only the exact network \(model.width 1\)"):
        M.load_flownet_weights(M.build("flownet_subnet", (2, 16, 64), width=0.25), path)


def test_conv_output_size_matches_a_forward_pass():
    enc = M.FlowNetSEncoder()
    for hw in [(16, 256), (7, 33), (64, 90)]:
        with torch.no_grad():
            y = enc(torch.zeros(1, 6, *hw))
        assert conv_output_size(enc, hw) == tuple(y.shape[2:])


def test_resnet18_parameter_count_matches_torchvision_by_hand():
    # torchvision resnet18 (3-channel stem, 1000 classes) has 11,689,512 parameters
    stem_3ch, stem_2ch = 64 * 3 * 7 * 7, 64 * 2 * 7 * 7
    fc_1000, fc_6 = 512 * 1000 + 1000, 512 * 6 + 6
    expected = 11_689_512 - stem_3ch + stem_2ch - fc_1000 + fc_6
    model = M.build("resnet18", (2, 16, 256))
    assert M.n_parameters(model) == expected == 11_176_454
    blocks = [m for m in model.modules() if type(m).__name__ == "BasicBlock"]
    assert len(blocks) == 8 and [b.conv2.out_channels for b in blocks[::2]] == [64, 128, 256, 512]


def test_single_branch_head_has_one_six_output_branch():
    two = M.build("deeppco", (2, 16, 256))
    one = M.build("deeppco_single_branch", (2, 16, 256))
    assert [m.out_features for m in two.translation.head.modules() if isinstance(m, nn.Linear)] \
        == [512, 128, 3, 128, 3]
    assert [m.out_features for m in one.translation.head.modules() if isinstance(m, nn.Linear)] \
        == [512, 128, 6]


def test_bad_names_options_and_shapes_are_named():
    with pytest.raises(M.ModelError, match="unknown.*deeppco"):
        M.build("deep_pco", (2, 16, 256))
    with pytest.raises(M.ModelError, match="takes no option hidden"):
        M.build("deeppco", (2, 16, 256), hidden=3)
    with pytest.raises(M.ModelError, match=r"\(2, H, W\)"):
        M.build("deeppco", (3, 16, 256))
    with pytest.raises(M.ModelError, match="C = 3K"):
        M.build("pointgrid", (12, 16, 16, 4))
    model = M.build("translation_subnet", (2, 16, 256))
    with pytest.raises(M.ModelError, match=r"built for input \(B, 2, 16, 256\)"):
        model(torch.zeros(1, 2, 16, 128))


def test_pose_loss_matches_hand_computation():
    target = torch.tensor([[1.0, 0.0, 0.0, 0.0, 0.0, 0.01]])
    heads = torch.tensor([[[0.9, 0.1, 0.0, 0.0, 0.0, 0.03]],    # translation sub-net
                          [[1.2, 0.0, 0.0, 0.0, 0.02, 0.01]]])  # FlowNet sub-net
    # head 1: MSE(p) = (0.01 + 0.01) / 3, MSE(q) = 0.0004 / 3; head 2: 0.04 / 3, 0.0004 / 3
    l1 = 0.02 / 3 + 100 * 0.0004 / 3
    l2 = 0.04 / 3 + 100 * 0.0004 / 3
    assert M.pose_loss(heads, target).item() == pytest.approx(l1 + l2, rel=1e-6)
    assert M.pose_loss(heads[0], target, k=1.0).item() == pytest.approx(0.0204 / 3, rel=1e-6)
    with pytest.raises(M.ModelError, match="does not end in"):
        M.pose_loss(heads, torch.zeros(2, 6))


# --- FlowNetS checkpoints in FlowNetPytorch's exact format ------------------------------------


def _flownets_reference(batch_norm: bool) -> nn.Sequential:
    """FlowNetPytorch's conv(batchNorm, ...) blocks, built as that repository does."""
    blocks = []
    for name, c_in, c_out, k, s in M.flownet.FLOWNETS_LAYERS:
        conv = nn.Conv2d(c_in, c_out, k, s, (k - 1) // 2, bias=not batch_norm)
        layers = [conv, nn.BatchNorm2d(c_out)] if batch_norm else [conv]
        blocks.append((name, nn.Sequential(*layers, nn.LeakyReLU(0.1, inplace=True))))
    return nn.Sequential(OrderedDict(blocks))


def _save_checkpoint(path, batch_norm: bool):
    torch.manual_seed(1)
    ref = _flownets_reference(batch_norm)
    if batch_norm:
        for m in ref.modules():
            if isinstance(m, nn.BatchNorm2d):  # non-trivial frozen statistics to fold
                m.running_mean.uniform_(-0.2, 0.2)
                m.running_var.uniform_(0.5, 2.0)
                m.weight.data.uniform_(0.5, 1.5)
                m.bias.data.uniform_(-0.1, 0.1)
    state = dict(ref.state_dict())
    state["deconv5.0.weight"] = torch.zeros(1024, 512, 4, 4)  # decoder: must be ignored
    state["predict_flow6.weight"] = torch.zeros(2, 1024, 3, 3)
    state["upsampled_flow6_to_5.weight"] = torch.zeros(2, 2, 4, 4)
    torch.save({"epoch": 300, "arch": "flownets_bn" if batch_norm else "flownets",
                "state_dict": state, "best_EPE": 1.951, "div_flow": 20}, path)
    return ref.eval()


@pytest.mark.parametrize("batch_norm", [False, True])
def test_load_flownet_weights_both_layouts(tmp_path, batch_norm):
    path = tmp_path / "flownets.pth.tar"
    ref = _save_checkpoint(path, batch_norm)
    model = M.build("deeppco", (2, 16, 64)).eval()
    report = M.load_flownet_weights(model, path, verbose=False, input_mean=(0.0,) * 6)
    assert len(report.loaded) == 10 and not report.missing
    assert ("batchnorm" in report.layout) == batch_norm
    assert report.ignored == ["deconv5.0.weight", "predict_flow6.weight",
                              "upsampled_flow6_to_5.weight"]
    x6 = _batch((6, 16, 64), b=1)
    with torch.no_grad():
        assert torch.allclose(model.flownet.encoder(x6), ref(x6), rtol=1e-4, atol=1e-5)
    if not batch_norm:
        assert torch.equal(model.flownet.encoder.conv6_1[0].bias, ref.conv6_1[0].bias)


def test_load_flownet_weights_reports_missing_layers_and_finds_deepvo_encoder(tmp_path):
    ref = _flownets_reference(False)
    state = {k: v for k, v in ref.state_dict().items() if not k.startswith("conv6")}
    torch.save({"state_dict": state}, tmp_path / "partial.pth")
    model = M.build("deepvo", (2, 2, 16, 64))
    report = M.load_flownet_weights(model, tmp_path / "partial.pth", verbose=False)
    assert report.missing == ["conv6", "conv6_1"] and len(report.loaded) == 8
    assert torch.equal(model.encoder.conv1[0].weight, ref.conv1[0].weight)
    assert "missing 2 layers" in str(report)


class _TrainingArgs:
    """Stands for the argparse namespace some training scripts pickle beside the weights."""


def test_load_flownet_weights_fails_clearly_on_bad_files(tmp_path):
    model = M.build("flownet_subnet", (2, 16, 64))
    junk = tmp_path / "junk.pth"
    junk.write_bytes(b"this is not a checkpoint")
    with pytest.raises(M.FlowNetWeightsError, match="junk.pth: not a torch file"):
        M.load_flownet_weights(model, junk)
    torch.save({"state_dict": {"fc.weight": torch.zeros(3, 3)}}, tmp_path / "other.pth")
    with pytest.raises(M.FlowNetWeightsError, match="other.pth: none of the FlowNetS"):
        M.load_flownet_weights(model, tmp_path / "other.pth")
    torch.save([1, 2, 3], tmp_path / "list.pth")
    with pytest.raises(M.FlowNetWeightsError, match="list.pth: expected a dict"):
        M.load_flownet_weights(model, tmp_path / "list.pth")
    state = _flownets_reference(False).state_dict()
    state["conv2.0.weight"] = torch.zeros(128, 64, 3, 3)
    torch.save({"state_dict": state}, tmp_path / "shape.pth")
    before = model.encoder.conv1[0].weight.clone()
    bad_shape = r"'conv2.0.weight' has shape \(128, 64, 3, 3\)"
    with pytest.raises(M.FlowNetWeightsError, match=bad_shape):
        M.load_flownet_weights(model, tmp_path / "shape.pth")
    assert torch.equal(model.encoder.conv1[0].weight, before)  # nothing half-loaded
    conv1 = {"conv1.0.weight": torch.ones(64, 6, 7, 7), "conv1.0.bias": torch.ones(64)}
    torch.save({"state_dict": conv1, "args": _TrainingArgs()}, tmp_path / "objects.pth")
    with pytest.raises(M.FlowNetWeightsError, match="objects.pth: holds Python objects"):
        M.load_flownet_weights(model, tmp_path / "objects.pth")
    report = M.load_flownet_weights(model, tmp_path / "objects.pth", trusted=True, verbose=False)
    assert report.loaded == ["conv1"] and len(report.missing) == 9
    assert torch.equal(model.encoder.conv1[0].weight.detach(), conv1["conv1.0.weight"])
    with pytest.raises(M.FlowNetWeightsError, match="no such file"):
        M.load_flownet_weights(model, tmp_path / "absent.pth")
    with pytest.raises(M.ModelError, match="0 FlowNetS encoders"):
        M.load_flownet_weights(M.build("resnet18", (2, 16, 64)), tmp_path / "shape.pth")


def _layers(model):
    """(name, output width, in the FC pose head of ``pco.models.heads``) of every layer with
    weights: convolutions, FC layers, LSTMs."""
    from pco.models.heads import HEADS

    heads = [n for n, m in model.named_modules() if isinstance(m, tuple(HEADS.values()))]
    out = []
    for name, m in model.named_modules():
        for attr in ("out_channels", "out_features", "hidden_size"):
            if hasattr(m, attr) and isinstance(getattr(m, attr), int):
                out.append((name, getattr(m, attr), any(name.startswith(f"{h}.") for h in heads)))
                break
    return out


@pytest.mark.parametrize("name", M.names())
def test_model_width_scales_every_layer_of_every_model_but_the_pose_outputs(name):
    from pco.training.train import build_options

    quarter_cfg = load_config("tiny", {"model.width": 0.25})
    full_cfg = load_config("tiny", {"model.width": 1.0})
    shape = M.input_shape(name, quarter_cfg.encoding, window=2)
    assert build_options(name, quarter_cfg)["width"] == 0.25
    full = _layers(M.build(name, shape, **build_options(name, full_cfg)))
    quarter = _layers(M.build(name, shape, **build_options(name, quarter_cfg)))
    assert [n[0] for n in quarter] == [n[0] for n in full] and len(full) >= 3
    for (layer, f, in_head), (_, q, _) in zip(full, quarter):
        # kept: a pose output (3 or 6: translation, orientation or both) and the FC layers of
        # the two-branch head (pco.models.heads: FC 512 / 128 at every width); others / 4
        kept = f in (3, 6) or in_head
        assert q == (f if kept else max(1, round(f / 4))), (layer, f, q)
    assert sum(f not in (3, 6) and not in_head for _, f, in_head in full) >= 2


def test_the_flownets_translation_design_is_flownets_ten_layers_on_the_pair():
    from pco.models.flownet import FLOWNETS_LAYERS
    from pco.training.train import build_options

    strided = M.build("translation_subnet", (2, 16, 256), width=0.25)
    flownets = M.build("translation_subnet", (2, 16, 256), width=0.25, translation="flownets")
    encoder = M.FlowNetSEncoder(width=0.25)
    assert [n for n, _ in strided.convs.named_children()] == [f"conv{i}" for i in range(1, 7)]
    assert [n for n, _ in flownets.convs.named_children()] == [n for n, *_ in FLOWNETS_LAYERS]
    for (name, ours), (_, theirs) in zip(flownets.convs.named_children(), encoder.named_children()):
        a, b = ours[0], theirs[0]  # FlowNetS's layer, but conv1 takes the 2 depth images
        assert (a.in_channels, a.out_channels) == (2 if name == "conv1" else b.in_channels,
                                                   b.out_channels), name
        assert (a.kernel_size, a.stride, a.padding) == (b.kernel_size, b.stride, b.padding), name
        assert isinstance(ours[1], nn.LeakyReLU) and ours[1].negative_slope == 0.1
    with torch.no_grad():
        assert flownets(torch.zeros(3, 2, 16, 256)).shape == (3, 6)
    assert M.n_parameters(flownets) > 3 * M.n_parameters(strided)
    # the profile's setting reaches every model with a Translation Sub-Network, and only those
    cfg = load_config("tiny", {"model.translation": "flownets"})
    for name in ("deeppco", "translation_subnet", "deeppco_single_branch", "deeppco_augmented"):
        model = M.build(name, (2, 16, 256), **build_options(name, cfg))
        convs = (model.translation if hasattr(model, "translation") else model).convs
        assert "conv6_1" in dict(convs.named_children()), name
    assert "translation" not in build_options("flownet_subnet", cfg)
    assert "translation" not in build_options("two_stream", cfg)
    assert build_options("deeppco", load_config("tiny"))["translation"] == "strided"
    with pytest.raises(M.ModelError, match="translation 'vgg': expected one of strided, "
                                           "flownets, flownets_strided"):
        M.build("deeppco", (2, 16, 256), translation="vgg")
    with pytest.raises(Exception, match=r"model.translation: strided\|flownets\|flownets_strided"):
        load_config("tiny", {"model.translation": "vgg"})


def test_the_flownets_strided_design_is_flownets_layers_of_stride_two_and_costs_less():
    from pco.models.flownet import FLOWNETS_LAYERS

    full = M.build("translation_subnet", (2, 16, 256), width=0.25, translation="flownets")
    cut = M.build("translation_subnet", (2, 16, 256), width=0.25, translation="flownets_strided")
    names = [n for n, _ in cut.convs.named_children()]
    assert names == [f"conv{i}" for i in range(1, 7)]  # conv3_1 ... conv6_1 left out
    assert names == [n for n, *_, stride in FLOWNETS_LAYERS if stride == 2]
    layers = dict(full.convs.named_children())
    for name, conv in cut.convs.named_children():  # each kept layer as in the ten-layer design
        a, b = conv[0], layers[name][0]
        assert (a.in_channels, a.out_channels, a.kernel_size, a.stride, a.padding) == (
            b.in_channels, b.out_channels, b.kernel_size, b.stride, b.padding), name
    assert cut.convs.conv4[0].in_channels == 64  # conv3's 256 / 4 (not conv3_1's)
    with torch.no_grad():
        assert cut(torch.zeros(2, 2, 16, 256)).shape == (2, 6)
    assert M.n_parameters(cut) < M.n_parameters(full)
    assert load_config("tiny", {"model.translation": "flownets_strided"}).model.translation == \
        "flownets_strided"


def test_translation_layers_are_the_convs_the_sub_network_builds():
    from pco.models.deeppco import TRANSLATION_DESIGNS

    for design in TRANSLATION_DESIGNS:
        for width in (1.0, 0.25):
            net = M.build("translation_subnet", (2, 16, 256), width=width, translation=design)
            built = [(name, layer[0].in_channels, layer[0].out_channels,
                      layer[0].kernel_size[0], layer[0].stride[0])
                     for name, layer in net.convs.named_children()]
            assert M.translation_layers(design, width) == built, (design, width)
    assert M.translation_layers("strided")[0] == ("conv1", 2, 32, 5, 2)
    assert M.translation_layers("flownets_strided", 0.25)[0] == ("conv1", 2, 16, 7, 2)
    with pytest.raises(M.ModelError, match="translation 'vgg'"):
        M.translation_layers("vgg")
