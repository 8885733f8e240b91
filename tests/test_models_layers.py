"""The shared blocks against PyTorch's own: same values and gradients, and fp32 under autocast."""

import pytest
import torch
import torch.nn as nn

from posereg.models.layers import LocalResponseNorm, LSTMStack


@pytest.mark.parametrize("size", [5, 4, 1])
def test_local_response_norm_matches_pytorchs_in_value_and_gradient(size):
    torch.manual_seed(0)
    x = (3 * torch.randn(2, 7, 3, 4)).requires_grad_()  # large enough that the window term matters
    ours, theirs = LocalResponseNorm(size, alpha=0.5, beta=0.75, k=2.0), nn.LocalResponseNorm(size, 0.5, 0.75, 2.0)
    a, b = ours(x), theirs(x)
    torch.testing.assert_close(a, b, rtol=1e-6, atol=1e-6)
    ga, = torch.autograd.grad(a.square().sum(), x)
    gb, = torch.autograd.grad(b.square().sum(), x)
    torch.testing.assert_close(ga, gb, rtol=1e-5, atol=1e-6)
    assert (a - x).abs().max() > 0.1  # the normalisation did something


def test_local_response_norm_runs_in_fp32_under_autocast_on_channels_last():
    x = torch.randn(2, 6, 5, 5).contiguous(memory_format=torch.channels_last)
    with torch.autocast("cpu", dtype=torch.bfloat16):
        y = LocalResponseNorm(5)(x.to(torch.bfloat16))
    assert y.dtype == torch.float32
    torch.testing.assert_close(y, nn.LocalResponseNorm(5)(x.to(torch.bfloat16).float()))


def test_lstm_stack_reads_its_layers_in_turn_in_fp32_under_autocast():
    torch.manual_seed(0)
    stack = LSTMStack((6, 5, 3))
    seq = torch.randn(2, 4, 6)
    with torch.autocast("cpu", dtype=torch.bfloat16):
        out = stack(seq.to(torch.bfloat16))
    assert out.shape == (2, 4, 3) and out.dtype == torch.float32
    h, _ = stack[0](seq.to(torch.bfloat16).float())
    expected, _ = stack[1](h)
    torch.testing.assert_close(out, expected)
    assert [k for k, _ in stack.named_parameters()][0] == "0.weight_ih_l0"  # checkpoint keys as a ModuleList's
    assert len(LSTMStack(())) == 0


def test_a_pose_head_scales_what_its_weights_add_by_each_outputs_spread():
    from posereg.models.layers import PoseHead, scale_heads, start_at

    torch.manual_seed(0)
    head = PoseHead(5)
    x = torch.randn(3, 5)
    plain = head(x)
    start = torch.tensor([1.0, 2.0, 3.0, 1.0, 0.0, 0.0, 0.0])
    spread = torch.tensor([1.0, 0.5, 2.0, 0.01, 0.02, 0.03, 0.04])
    model = nn.Sequential(head)
    start_at(model, start)
    scale_heads(model, spread)
    torch.testing.assert_close(head(x), start + plain * spread)  # the biases were zero: plain is W x
    assert "scale" in head.state_dict()  # saved with the weights, so a loaded model predicts alike
