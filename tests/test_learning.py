"""Every model family learns: short real training runs on a tiny rendered room, scored on views they did not train on.

"Learns" here means the median position and rotation errors on held-out frames end below the chance
baseline's (the training split's mean pose for every image), the bar a network that ignores its input
reaches with an L2 loss. Each run is a few hundred images of real Adam steps through the Trainer that
`dvc repro` uses, with ground-truth labels (SfM is tested on its own).
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest
import torch
from conftest import PLAIN_TRAIN

from posereg.capture.room import render_room
from posereg.chance import mean_pose
from posereg.geometry import normalize_quat, rotation_error_deg
from posereg.inference import predict_standardized
from posereg.training import TrainData, Trainer, resolve_variant

FRAMES, WIDTH, HEIGHT = 60, 96, 72
TRAIN = {**PLAIN_TRAIN, "optimizer": "adam", "lr": 1e-3, "lr_schedule": "cosine", "warmup_steps": 10, "epochs": 12,
         "batch_size": 8, "image_size": 48, "precision": "auto", "threads": 1}

# Per family: the variant's settings (the defaults' fixes included: LRN's lower lr, SpaceYNet's partition dropout).
FAMILIES = {
    "posenet_lrn": {"arch": "posenet", "norm": "lrn", "lr": 3e-4},
    "posenet_bn": {"arch": "posenet", "norm": "batch"},
    "contextualnet": {"arch": "contextualnet", "norm": "batch", "sequence_window": 3, "epochs": 8},
    "spaceynet_v1": {"arch": "spaceynet_v1", "base_width": 8, "partition_dropout": 0.0, "depth_weight": 1.0,
                     "epochs": 30},
    "spaceynet_v2": {"arch": "spaceynet_v2", "base_width": 8, "lstm_hidden": [64, 50], "partition_dropout": 0.0,
                     "depth_weight": 1.0, "epochs": 30},
    "spaceynet_v2_temporal": {"arch": "spaceynet_v2", "base_width": 8, "lstm_hidden": [64, 50], "sequence_window": 3,
                              "partition_dropout": 0.0, "depth_weight": 1.0, "epochs": 12},
    "posecap": {"arch": "posecap", "conv_channels": 32, "primary_types": 8, "epochs": 20},
    "posecap_split": {"arch": "posecap_split", "conv_channels": 32, "primary_types": 8, "epochs": 20},
    "emposecap": {"arch": "emposecap", "primary_types": 8, "convcaps1_types": 8, "convcaps2_types": 8,
                  "image_size": 24, "routing_iterations": 2, "lr": 1e-2, "epochs": 16},
}


@pytest.fixture(scope="module")
def room():
    """A 60-frame handheld walk split 70/30 at random; positions z-scored on the training frames."""
    capture = render_room(FRAMES, WIDTH, HEIGHT, "handheld", seed=1, fov_deg=70.0)
    order = np.random.default_rng(0).permutation(FRAMES)
    train, test = np.sort(order[: int(0.7 * FRAMES)]), np.sort(order[int(0.7 * FRAMES):])
    mean, std = capture.centres[train].mean(0), capture.centres[train].std(0)
    targets = np.hstack([(capture.centres - mean) / std, capture.quats]).astype(np.float32)
    return capture, train, test, mean, std, torch.from_numpy(targets)


def images(capture, rows, size: int) -> torch.Tensor:
    out = np.stack([cv2.resize(capture.images[r], (size, size), interpolation=cv2.INTER_AREA) for r in rows])
    return torch.from_numpy(out).permute(0, 3, 1, 2).contiguous()


def depths(capture, rows, size: int) -> torch.Tensor:
    out = np.stack([cv2.resize(capture.depths_mm[r], (size, size), interpolation=cv2.INTER_NEAREST) for r in rows])
    return torch.from_numpy(np.clip(out / 10000.0, 0, 1).astype(np.float32))[:, None]


@pytest.mark.parametrize("family", list(FAMILIES))
def test_family_beats_chance_on_unseen_frames(room, family):
    capture, train, test, mean, std, targets = room
    params = {"seeds": [0], "loss": "l2", "train": TRAIN, "models": {family: FAMILIES[family]}}
    arch, options, cfg = resolve_variant(params, family)
    data = TrainData(images(capture, train, cfg.image_size), targets[train], np.zeros(len(train), int),
                     depths(capture, train, cfg.image_size) if cfg.depth_weight else None)
    model = Trainer(arch, options, cfg, data, seed=0, variant=family).fit().eval()
    raw = predict_standardized(model, images(capture, test, cfg.image_size), np.zeros(len(test), int))
    pos_err = np.linalg.norm(raw[:, :3] * std + mean - capture.centres[test], axis=1)
    rot_err = rotation_error_deg(normalize_quat(raw[:, 3:7]), capture.quats[test])
    centre, quat = mean_pose(capture.centres[train], capture.quats[train])
    chance_pos = np.linalg.norm(centre - capture.centres[test], axis=1)
    chance_rot = rotation_error_deg(np.tile(quat, (len(test), 1)), capture.quats[test])
    assert np.median(chance_rot) > 2.0  # the capture turns: rotation is there to be learned
    assert np.median(pos_err) < np.median(chance_pos), (np.median(pos_err), np.median(chance_pos))
    assert np.median(rot_err) < np.median(chance_rot), (np.median(rot_err), np.median(chance_rot))


def test_the_seed000_target_learns_raw_positions_and_euler_angles(room):
    """train.target: euler_xyz_deg with standardize.method: none (the ultrasound PoseNet thesis §2.1, §2.3): raw positions and
    degrees, decoded to quaternions through the trainer's own target."""
    from posereg.poses import PoseStats

    capture, train, test, _, _, _ = room
    raw_targets = torch.from_numpy(np.hstack([capture.centres, capture.quats]).astype(np.float32))
    params = {"seeds": [0], "loss": "l1", "train": {**TRAIN, "target": "euler_xyz_deg"},
              "models": {"v": FAMILIES["posenet_bn"]}}
    arch, options, cfg = resolve_variant(params, "v")
    data = TrainData(images(capture, train, cfg.image_size), raw_targets[train], np.zeros(len(train), int))
    trainer = Trainer(arch, options, cfg, data, seed=0, variant="v")
    model = trainer.fit().eval()
    assert trainer.pose_target.kind == "euler_xyz_deg" and trainer.loss.weights[6].item() == 0.0
    raw = predict_standardized(model, images(capture, test, cfg.image_size), np.zeros(len(test), int))
    pos, q = trainer.pose_target.decode(raw, PoseStats([0.0] * 3, [1.0] * 3, [False] * 3, "m"))
    centre, quat = mean_pose(capture.centres[train], capture.quats[train])
    chance_pos = np.median(np.linalg.norm(centre - capture.centres[test], axis=1))
    chance_rot = np.median(rotation_error_deg(np.tile(quat, (len(test), 1)), capture.quats[test]))
    assert np.median(np.linalg.norm(pos - capture.centres[test], axis=1)) < chance_pos
    assert np.median(rotation_error_deg(q, capture.quats[test])) < chance_rot
