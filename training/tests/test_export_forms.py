"""The ViT's export forms are the training forward's functions: the softmax without max
subtraction (used when the weights bound the logits) and the channel-sum form of the 1x1 conv."""

import math
import re

import pytest
import torch
import torch.nn as nn

from vitastar_train.models import ViTGuidance, channel_mix


def test_channel_mix_equals_the_1x1_conv():
    torch.manual_seed(0)
    conv = nn.Conv2d(7, 1, 1)
    x = torch.randn(2, 7, 20, 36)
    assert torch.allclose(channel_mix(x, conv), conv(x), atol=1e-6)


def test_channel_mix_of_chosen_channels_equals_the_1x1_conv_of_those():
    torch.manual_seed(0)
    conv = nn.Conv2d(2, 1, 1)
    x = torch.randn(2, 9, 20, 36)
    assert torch.allclose(channel_mix(x, conv, [0, 3]), conv(x[:, [0, 3]]), atol=1e-6)


def test_light_decoder_options_are_kept_in_the_config_and_checked(tmp_path):
    from vitastar_train.export import load_checkpoint

    cfg = dict(stem=8, dim=48, heads=3, fuse="depthwise", pixel_channels=[0, 3])
    torch.manual_seed(2)
    model = ViTGuidance(**cfg).eval()
    assert model.fuse.groups == 8 and model.pixel.in_channels == 2
    assert {k: model.config[k] for k in cfg} == cfg
    # A default ViT's config has neither key (checkpoints written before the options load as before).
    assert "fuse" not in ViTGuidance().config and "pixel_channels" not in ViTGuidance().config
    assert ViTGuidance(fuse="none").fuse is None
    x = torch.randn(1, 9, 64, 128)
    with torch.no_grad():
        y = model(x)
    assert y.shape == (1, 1, 64, 128) and bool(((y > 0) & (y < 1)).all())
    # The checkpoint round trip rebuilds the same function.
    ck = tmp_path / "light.pt"
    torch.save(dict(kind="vit", config=model.config, state_dict=model.state_dict()), ck)
    again, _ = load_checkpoint(ck)
    with torch.no_grad():
        assert torch.equal(again(x), y)
    for bad, msg in ((dict(fuse="3x3"), "fuse must be conv, depthwise or none, not '3x3'"),
                     (dict(pixel_channels=[]), "pixel_channels must list input channels in 0..8"),
                     (dict(pixel_channels=[9]), "pixel_channels must list input channels in 0..8")):
        with pytest.raises(ValueError, match=re.escape(msg)):
            ViTGuidance(**bad)


def test_logit_bound_holds_and_bounded_softmax_is_the_same_function():
    torch.manual_seed(1)
    model = ViTGuidance().eval()
    bound = model.attention_logit_bound()
    assert 0.0 < bound < math.inf
    # The largest logit met on random inputs stays under the bound (recorded from the projected
    # tokens each block's attention receives).
    seen = []

    def recording(attn):
        attend = attn.attend

        def wrapped(qkv):
            n, t, d3 = qkv.shape
            q = qkv.reshape(n, t, 3, attn.heads, d3 // 3 // attn.heads).permute(2, 0, 3, 1, 4)
            seen.append(float((torch.matmul(q[0], q[1].transpose(-2, -1)) * attn.scale).abs().max()))
            return attend(qkv)

        return wrapped

    for blk in model.blocks:
        blk.attn.attend = recording(blk.attn)
    x = torch.randn(1, model.config["in_channels"], 128, 192) * 5.0
    with torch.no_grad():
        plain = model(x)
        model.set_bounded_softmax(True)
        bounded = model(x)
        model.set_bounded_softmax(False)
    for blk in model.blocks:
        del blk.attn.attend
    assert seen and max(seen) <= bound
    assert torch.allclose(plain, bounded, atol=1e-6), float((plain - bounded).abs().max())
    assert all(not blk.attn.bounded_logits for blk in model.blocks)


def test_bound_grows_with_the_weights():
    model = ViTGuidance()
    b0 = model.attention_logit_bound()
    with torch.no_grad():
        for blk in model.blocks:
            blk.attn.qkv.weight.mul_(10.0)
    # q and k each scale by about 10 (the biases do not), so the bound by about 100.
    assert model.attention_logit_bound() > 50 * b0


def test_export_picks_the_softmax_form_from_the_bound(tmp_path):
    import onnx

    from vitastar_train.export import SOFTMAX_BOUND_LIMIT, check_onnx, export

    torch.manual_seed(2)
    model = ViTGuidance().eval()
    small = export(model, tmp_path / "small.onnx")
    ops = {n.op_type for n in onnx.load(str(tmp_path / "small.onnx")).graph.node}
    assert small["attention_logit_bound"] <= SOFTMAX_BOUND_LIMIT
    assert "Softmax" not in ops and "Exp" in ops
    with torch.no_grad():
        for blk in model.blocks:
            blk.attn.qkv.weight.mul_(30.0)
    large = export(model, tmp_path / "large.onnx")
    ops = {n.op_type for n in onnx.load(str(tmp_path / "large.onnx")).graph.node}
    assert large["attention_logit_bound"] > SOFTMAX_BOUND_LIMIT and large["softmax"] == "Softmax"
    assert "Softmax" in ops
    # Both files compute the training forward (plain softmax), and the model is left as it was.
    assert all(not blk.attn.bounded_logits for blk in model.blocks)
    assert check_onnx(model, tmp_path / "large.onnx", sides=((64, 64),)) < 1e-4


def test_start_at_wastar_makes_the_output_one_half_everywhere():
    from vitastar_train.models import CNNGuidance
    from vitastar_train.train import start_at_wastar

    torch.manual_seed(3)
    for model in (ViTGuidance(), CNNGuidance()):
        x = torch.randn(2, model.config["in_channels"], 64, 128)
        with torch.no_grad():
            before = model(x)
        start_at_wastar(model)
        with torch.no_grad():
            after = model(x)
        assert not torch.all(before == 0.5)
        assert torch.all(after == 0.5), (model.kind, float((after - 0.5).abs().max()))


def test_folded_layer_norms_are_the_same_function_and_keep_the_logit_bound():
    import copy

    torch.manual_seed(3)
    model = ViTGuidance(stem=8, dim=48, heads=3, fuse="depthwise", pixel_channels=[0, 3]).eval()
    # Norms with non-trivial affine parts, as trained ones have.
    with torch.no_grad():
        for blk in model.blocks:
            for norm in (blk.norm1, blk.norm2):
                norm.weight.uniform_(0.5, 1.5)
                norm.bias.uniform_(-0.3, 0.3)
    folded = copy.deepcopy(model)
    folded.fold_layer_norms()
    for blk in folded.blocks:
        for norm in (blk.norm1, blk.norm2):
            assert torch.equal(norm.weight, torch.ones_like(norm.weight))
            assert torch.equal(norm.bias, torch.zeros_like(norm.bias))
    x = torch.randn(2, 9, 64, 128)
    with torch.no_grad():
        assert torch.allclose(folded(x), model(x), atol=1e-5)
    assert math.isclose(folded.attention_logit_bound(), model.attention_logit_bound(), rel_tol=1e-6)


def test_the_block_projects_tokens_before_the_window_partition():
    # q/k/v per token before the shift and partition: the same function as projecting inside
    # the windows (the original layout).
    torch.manual_seed(4)
    model = ViTGuidance(dim=48, heads=3).eval()
    x = torch.randn(1, 8, 8, 48)
    for blk in model.blocks:
        s, d = blk.window, 48
        with torch.no_grad():
            y = blk.norm1(x)
            if blk.shift:
                y = torch.roll(y, shifts=(-(s // 2), -(s // 2)), dims=(1, 2))
            y = y.reshape(1, 8 // s, s, 8 // s, s, d).permute(0, 1, 3, 2, 4, 5).reshape(-1, s * s, d)
            y = blk.attn(y)
            y = y.reshape(1, 8 // s, 8 // s, s, s, d).permute(0, 1, 3, 2, 4, 5).reshape(1, 8, 8, d)
            if blk.shift:
                y = torch.roll(y, shifts=(s // 2, s // 2), dims=(1, 2))
            y = x + y
            ref = y + blk.mlp(blk.norm2(y))
            assert torch.allclose(blk(x), ref, atol=1e-5)
