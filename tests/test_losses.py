"""Every loss against a value computed by hand."""

import math

import numpy as np
import pytest
import torch

from posereg.errors import PoseregError
from posereg.geometry import project, quat_to_rotmat
from posereg.losses import PoseLoss, ReprojectionTargets, balanced_beta, quat_to_rotmat_torch

PRED = torch.tensor([[1.0, 2.0, 2.0, 1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0]])
TARGET = torch.tensor([[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0]])


def test_l2_and_l1_by_hand():
    # row 1: position diff (1, 2, 2), quaternion 0; row 2: position (0, 0, -1), quaternion (-1, 1, 0, 0)
    l2 = PoseLoss("l2", beta=2.0)(PRED, TARGET)[0].item()
    assert l2 == pytest.approx(((1 + 4 + 4) + (1 + 2 * (1 + 1))) / 2)
    l1 = PoseLoss("l1", beta=2.0)(PRED, TARGET)[0].item()
    assert l1 == pytest.approx(((1 + 2 + 2) + (1 + 2 * 2)) / 2)


def test_scaled_losses_use_training_ranges_only():
    train = torch.tensor([[0.0, 0, 0, 1, 0, 0, 0], [2.0, 4, 1, 1, 0.5, 0, 0]])  # ranges 2, 4, 1, 0->1, 0.5, 0->1, 0->1
    loss = PoseLoss("scaled_l1", 1.0, train_targets=train, range_floor=0.0)
    got = loss(PRED, TARGET)[0].item()
    row1 = 1 / 2 + 2 / 4 + 2 / 1
    row2 = 1 / 1 + 1 / 1 + 1 / 0.5
    assert got == pytest.approx((row1 + row2) / 2)
    got2 = PoseLoss("scaled_l2", 1.0, train_targets=train, range_floor=0.0)(PRED, TARGET)[0].item()
    assert got2 == pytest.approx(((1 / 2 + 4 / 4 + 4 / 1) + (1 + 1 + 1 / 0.5)) / 2)
    with pytest.raises(ValueError):
        PoseLoss("scaled_l1", 1.0, range_floor=0.0)
    with pytest.raises(ValueError):  # the floor is train.scaled_range_floor's, never a default of its own
        PoseLoss("scaled_l1", 1.0, train_targets=train)


def test_the_range_floor_caps_the_weight_of_a_near_constant_element():
    # ranges 2, 4, 1, 0.01 (hand jitter), 0.5, 0, 0 against the widest 4: floored at 0.25 x 4 = 1
    train = torch.tensor([[0.0, 0, 0, 1, 0, 0, 0], [2.0, 4, 1, 0.99, 0.5, 0, 0]])
    plain = PoseLoss("scaled_l1", 1.0, train, range_floor=0.0).weights.tolist()
    assert plain == pytest.approx([1 / 2, 1 / 4, 1, 100, 2, 1, 1])  # the thesis's 1/range; a zero range weighs 1
    floored = PoseLoss("scaled_l1", 1.0, train, range_floor=0.25).weights.tolist()
    assert floored == pytest.approx([1 / 2, 1 / 4, 1, 1, 1, 1, 1])
    # the widest is taken over counted elements only: a masked-out element (weight 0) sets no floor
    masked = PoseLoss("scaled_l2", 1.0, train, mask=[1, 0, 1, 1, 1, 1, 1], range_floor=0.25).weights.tolist()
    assert masked == pytest.approx([1 / 2, 0, 1, 2, 2, 2, 2])


def test_a_mask_leaves_the_idle_output_out_of_every_element_wise_loss():
    # the Euler target's seventh output: row 2's qz difference is 0 anyway, so move it and check nothing changes
    mask = [1.0] * 6 + [0.0]
    moved = PRED.clone()
    moved[:, 6] += 5.0
    for kind in ("l2", "l1"):
        assert PoseLoss(kind, 2.0, mask=mask)(moved, TARGET)[0].item() == pytest.approx(
            PoseLoss(kind, 2.0)(PRED, TARGET)[0].item())
    train = torch.tensor([[0.0, 0, 0, 1, 0, 0, 0], [2.0, 4, 1, 1, 0.5, 0, 3]])
    assert PoseLoss("scaled_l2", 1.0, train, mask=mask, range_floor=0.0).weights[6].item() == 0.0


def test_posenet_loss_by_hand():
    got = PoseLoss("posenet", beta=500.0)(PRED, TARGET)[0].item()
    l_x = (3.0 + 1.0) / 2
    l_q = (0.0 + math.sqrt(2)) / 2
    assert got == pytest.approx(l_x + 500 * l_q)
    # a flagged axis (z here) is left out of the position norm: row 1 (1, 2, 0), row 2 (0, 0, 0)
    masked = PoseLoss("posenet", beta=500.0, mask=[1, 1, 0, 1, 1, 1, 1])(PRED, TARGET)[0].item()
    assert masked == pytest.approx(math.sqrt(5) / 2 + 500 * l_q)


def test_homoscedastic_starts_at_0_and_minus_3_and_learns():
    loss = PoseLoss("homoscedastic", 1.0)
    total, parts = loss(PRED, TARGET)
    l_x, l_q = 2.0, math.sqrt(2) / 2
    assert parts["position_term"] == pytest.approx(l_x)
    assert parts["rotation_term"] == pytest.approx(l_q * math.exp(3) - 3)
    assert total.item() == pytest.approx(l_x + l_q * math.exp(3) - 3)
    total.backward()
    assert loss.s_x.grad is not None and loss.s_q.grad is not None


def test_reprojection_loss_by_hand():
    K = torch.tensor([[100.0, 0, 50], [0, 100.0, 40], [0, 0, 1]])
    points = torch.tensor([[[0.0, 0.0, 2.0], [0.5, -0.2, 3.0]]])
    labels = torch.tensor([[0.0, 0, 0, 1, 0, 0, 0]])
    targets = ReprojectionTargets(points, torch.ones(1, 2, dtype=torch.bool), K, labels, torch.zeros(3), torch.ones(3))
    loss = PoseLoss("reprojection", 1.0, reprojection=targets)
    moved = torch.tensor([[0.1, 0.0, 0.0, 1, 0, 0, 0]])  # 0.1 to the right
    got = loss(moved, labels, torch.tensor([0]))[0].item()
    # each point shifts left by f * 0.1 / z pixels
    assert got == pytest.approx((100 * 0.1 / 2 + 100 * 0.1 / 3) / 2)
    # and agrees with the numpy projection of the geometry module
    uv = targets.project(moved, torch.tensor([0]))[0].numpy()
    np.testing.assert_allclose(uv, project(K.numpy(), [0.1, 0, 0], [1, 0, 0, 0], points[0].numpy()), atol=1e-4)


def test_reprojection_needs_an_sfm_model():
    with pytest.raises(PoseregError, match="reprojection"):
        PoseLoss("reprojection", 1.0)


def test_torch_rotation_matches_numpy():
    q = torch.tensor([[0.9, 0.1, -0.3, 0.2], [0.1, 0.7, 0.7, 0.1]])
    np.testing.assert_allclose(quat_to_rotmat_torch(q).numpy(), quat_to_rotmat(q.numpy()), atol=1e-6)


def test_unknown_loss():
    with pytest.raises(PoseregError, match="loss: expected one of"):
        PoseLoss("l3", 1.0)


# four training targets: positions z-scored-like, the quaternion turning by small steps about x
BALANCE = torch.tensor([[-1.0, 2.0, 0.0, 1.0, 0.00, 0, 0], [1.0, -2.0, 0.0, 1.0, 0.02, 0, 0],
                        [-1.0, -2.0, 0.0, 1.0, 0.04, 0, 0], [1.0, 2.0, 0.0, 1.0, 0.06, 0, 0]])


def test_auto_beta_balances_the_two_terms_of_the_mean_prediction_by_hand():
    # l2: position variances 1 + 4 + 0 = 5; qx's variance (0.03^2 + 0.01^2) * 2 / 4 = 0.0005
    assert balanced_beta("l2", BALANCE) == pytest.approx(5 / 0.0005)
    # l1: mean absolute deviations 1 + 2 + 0 = 3; qx's (0.03 + 0.01) * 2 / 4 = 0.02
    assert balanced_beta("l1", BALANCE) == pytest.approx(3 / 0.02)
    # posenet: the mean norm of (±1, ±2, 0) is sqrt(5); of qx's deviations, 0.02
    assert balanced_beta("posenet", BALANCE) == pytest.approx(math.sqrt(5) / 0.02)
    # scaled_l2 (no floor): weights 1/2, 1/4, -, 1/0.06 on qx; 1/2 + 4/4 over 0.0005/0.06
    assert balanced_beta("scaled_l2", BALANCE, range_floor=0.0) == pytest.approx(1.5 / (0.0005 / 0.06))
    # a masked axis counts for nothing: y left out leaves x's variance 1
    assert balanced_beta("l2", BALANCE, mask=[1, 0, 1, 1, 1, 1, 1]) == pytest.approx(1 / 0.0005)


def test_auto_beta_is_one_where_a_term_has_nothing_to_weigh():
    still = BALANCE.clone()
    still[:, 4] = 0.0  # no rotation at all
    assert balanced_beta("l2", still) == 1.0
    assert balanced_beta("l2", BALANCE, mask=[0, 0, 0, 1, 1, 1, 1]) == 1.0  # a rotation-only capture
    assert balanced_beta("homoscedastic", BALANCE) == 1.0 and balanced_beta("reprojection", BALANCE) == 1.0


def test_auto_beta_makes_the_mean_predictions_two_terms_equal():
    loss = PoseLoss("l1", "auto", train_targets=BALANCE)
    assert loss.beta == pytest.approx(150.0)
    mean = BALANCE.mean(0, keepdim=True).expand_as(BALANCE)
    position = PoseLoss("l1", 0.0)(mean, BALANCE)[0]
    total = loss(mean, BALANCE)[0]
    assert total.item() == pytest.approx(2 * position.item())
