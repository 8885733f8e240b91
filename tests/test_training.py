"""Variant resolution, schedules, early stopping and resume, on real training steps."""

from dataclasses import replace

import numpy as np
import pytest
import torch
from conftest import PLAIN_TRAIN

from posereg.data import to_input
from posereg.errors import PoseregError
from posereg.training import TrainData, Trainer, learning_rate, resolve_variant

PARAMS = {
    "seeds": [0],
    "loss": "l2",
    "train": {**PLAIN_TRAIN, "optimizer": "adam", "lr": 1e-3, "epochs": 2, "batch_size": 4, "image_size": 32,
              "precision": "fp32", "threads": 1, "resume_every_s": 0},
    "models": {"a": {"arch": "posenet", "norm": "batch"}, "b": {"arch": "posenet", "loss": "l1", "epochs": 3}},
}


def test_variant_overrides_and_top_level_loss():
    arch, options, cfg = resolve_variant(PARAMS, "a")
    assert (arch, options, cfg.loss, cfg.epochs) == ("posenet", {"norm": "batch"}, "l2", 2)
    _, _, cfg_b = resolve_variant(PARAMS, "b")
    assert (cfg_b.loss, cfg_b.epochs) == ("l1", 3)
    changed = {**PARAMS, "loss": "l1"}
    assert resolve_variant(changed, "a")[2].loss == "l1"


@pytest.mark.parametrize(
    "patch,message",
    [
        ({"train": {**PARAMS["train"], "lr": -0.1}}, r"models.a.lr: expected a number in \(0.0, inf\)"),
        ({"train": {**PARAMS["train"], "optimizer": "adamw"}}, "models.a.optimizer: expected one of"),
        ({"loss": "huber"}, "models.a.loss: expected one of"),
        ({"train": {**PARAMS["train"], "patience": 3}}, "validation_fraction"),
        ({"train": {**PARAMS["train"], "target": "euler_xyz_deg"}, "loss": "posenet"},
         r"models.a.loss: expected an element-wise loss .* with target: euler_xyz_deg"),
        ({"train": {**PARAMS["train"], "lr_schedule": "piecewise"}}, r"models.a.lr_steps: expected \[\[epochs, lr\]"),
        ({"train": {**PARAMS["train"], "lr_steps": [[0, 0.1]]}}, r"models.a.lr_steps: expected a list of \[epochs >= 1"),
        ({"train": {**PARAMS["train"], "lr_steps": [[10, -1]]}}, r"models.a.lr_steps: expected a list"),
    ],
)
def test_bad_settings_name_the_key(patch, message):
    with pytest.raises(PoseregError, match=message):
        resolve_variant({**PARAMS, **patch}, "a")


def test_a_capsule_net_is_built_for_its_variants_image_size():
    """One size story: the capsule grid's input_size is the variant's image_size, never a second setting."""
    params = {**PARAMS, "models": {"caps": {"arch": "posecap", "conv_channels": 8, "primary_types": 2, "image_size": 40}}}
    arch, options, cfg = resolve_variant(params, "caps")
    assert options["input_size"] == cfg.image_size == 40
    assert "input_size" not in resolve_variant(PARAMS, "a")[1]  # a GoogLeNet takes any size above its least
    params["models"]["caps"]["input_size"] = 40
    with pytest.raises(PoseregError, match=r"^models.caps.input_size: the network's input is the variant's image_size "
                                           r"\(40 px: train.image_size or models.caps.image_size\); remove input_size$"):
        resolve_variant(params, "caps")
    params["models"]["caps"].update(input_size=None, image_size=16)
    del params["models"]["caps"]["input_size"]
    with pytest.raises(PoseregError, match=r"^models.caps.image_size: 16 px does not suit posecap; expected at least 17"):
        resolve_variant(params, "caps")


def test_unknown_variant():
    with pytest.raises(PoseregError, match=r"models.c: unknown variant"):
        resolve_variant(PARAMS, "c")


def test_schedules():
    cfg = resolve_variant(PARAMS, "a")[2]
    exp = replace(cfg, lr_schedule="exponential", lr=0.1, lr_decay=0.5, decay_steps=10)
    assert learning_rate(exp, 20, 0) == pytest.approx(0.025)
    step = replace(cfg, lr_schedule="step", lr=0.1, lr_decay=0.1, step_epochs=2)
    assert [learning_rate(step, 0, e) for e in (0, 1, 2, 4)] == pytest.approx([0.1, 0.1, 0.01, 0.001])
    # cosine over 100 steps: lr at the start, half at the middle, 0 at the end; cos(pi/4) at a quarter
    cos = replace(cfg, lr_schedule="cosine", lr=0.2)
    assert [learning_rate(cos, t, 0, 100) for t in (0, 25, 50, 100)] == pytest.approx(
        [0.2, 0.1 * (1 + 2**-0.5), 0.1, 0.0])
    # Keras' time-based decay, per step: the SpaceYNet thesis's lr 0.00146 and decay lr / 500 epochs
    time = replace(cfg, lr_schedule="time", lr=0.00146, lr_decay=0.00146 / 500)
    assert [learning_rate(time, t, 0) for t in (0, 1000, 100_000)] == pytest.approx(
        [0.00146, 0.00146 / 1.00292, 0.00146 / 1.292])
    # warm-up multiplies any schedule by (step + 1) / warmup_steps until it reaches 1
    warm = replace(cfg, lr_schedule="none", lr=0.2, warmup_steps=4)
    assert [learning_rate(warm, t, 0) for t in (0, 1, 3, 10)] == pytest.approx([0.05, 0.1, 0.2, 0.2])
    assert learning_rate(replace(cos, warmup_steps=4), 1, 0, 100) == pytest.approx(0.5 * 0.1 * (1 + np.cos(np.pi / 100)))
    piece = replace(cos, lr_schedule="piecewise", lr_steps=[[2, 0.1], [3, 0.01], [1, 0.001]])
    assert [learning_rate(piece, 0, e) for e in (0, 1, 2, 4, 5, 9)] == pytest.approx([0.1, 0.1, 0.01, 0.01, 0.001, 0.001])


def tiny_data(n=12, seed=0) -> TrainData:
    g = torch.Generator().manual_seed(seed)
    images = torch.randint(0, 255, (n, 3, 32, 32), dtype=torch.uint8, generator=g)
    q = torch.nn.functional.normalize(torch.randn(n, 4, generator=g), dim=1)
    targets = torch.cat([torch.randn(n, 3, generator=g), q * q[:, :1].sign()], 1)
    return TrainData(images, targets, np.zeros(n, dtype=int))


@pytest.mark.parametrize("optimizer", ["sgd", "adam", "amsgrad", "adadelta", "rmsprop"])
def test_every_optimizer_takes_real_steps(optimizer):
    cfg = replace(resolve_variant(PARAMS, "a")[2], optimizer=optimizer, epochs=1)
    trainer = Trainer("posenet", {"norm": "batch"}, cfg, tiny_data(), seed=0, variant="a")
    before = [p.detach().clone() for p in trainer.model.parameters()]
    trainer.fit()
    assert any(not torch.equal(a, b) for a, b in zip(before, trainer.model.parameters()))
    assert np.isfinite(trainer.progress.history[-1]["train/loss"])


def test_max_steps_stops_a_smoke_run_mid_epoch_and_reads_from_params(caplog):
    """train.max_steps (protocol --paper --smoke): 12 samples at batch 4 are 3 steps an epoch; a cap of 4 stops
    in the second of 5 epochs, with that epoch's row logged, and its log line has nothing to go; without the key
    every epoch runs."""
    cfg = replace(resolve_variant(PARAMS, "a")[2], epochs=5)
    assert cfg.max_steps is None  # null in params.yaml: no cap
    capped = Trainer("posenet", {"norm": "batch"}, replace(cfg, max_steps=4), tiny_data(), seed=0, variant="a")
    with caplog.at_level("INFO", logger="posereg.training"):
        capped.fit()
    assert capped.progress.step == 4 and capped.progress.epoch == 2 and len(capped.progress.history) == 2
    epochs = [r.getMessage() for r in caplog.records if ": epoch " in r.getMessage()]
    assert len(epochs) == 2 and epochs[-1].endswith("elapsed, 0:00 to go")
    full = Trainer("posenet", {"norm": "batch"}, cfg, tiny_data(), seed=0, variant="a")
    full.fit()
    assert full.progress.step == 15 and full.progress.epoch == 5
    params = {**PARAMS, "train": {**PARAMS["train"], "max_steps": 4}}
    assert resolve_variant(params, "a")[2].max_steps == 4
    with pytest.raises(PoseregError, match="max_steps"):
        resolve_variant({**PARAMS, "train": {**PARAMS["train"], "max_steps": 0}}, "a")


def test_early_stopping_judges_a_validation_slice_of_the_training_split():
    cfg = replace(resolve_variant(PARAMS, "a")[2], epochs=6, validation_fraction=0.25, patience=1, lr=0.05)
    trainer = Trainer("posenet", {"norm": "batch"}, cfg, tiny_data(), seed=0, variant="a")
    assert len(trainer.val_samples) == 3 and len(trainer.train_samples) == 9
    assert set(trainer.val_samples.ravel()).isdisjoint(trainer.train_samples.ravel())
    trainer.fit()
    vals = [r["val/loss"] for r in trainer.progress.history]
    best = int(np.argmin(vals)) + 1
    assert trainer.summary()["best_epoch"] == best
    # stopped `patience` epochs after the best one, or ran out of epochs
    assert trainer.progress.epoch == min(6, best + 1)


def test_resume_ends_with_the_same_weights(tmp_path):
    cfg = replace(resolve_variant(PARAMS, "a")[2], epochs=3)
    full = Trainer("posenet", {"norm": "batch"}, cfg, tiny_data(), seed=0, variant="a").fit()
    state = tmp_path / "a.pt"
    # stopped after one epoch, as if killed; then a fresh trainer resumes from the saved state
    Trainer("posenet", {"norm": "batch"}, replace(cfg, epochs=1), tiny_data(), seed=0, variant="a").fit(resume_path=state)
    second = Trainer("posenet", {"norm": "batch"}, cfg, tiny_data(), seed=0, variant="a")
    resumed = second.fit(resume_path=state)
    assert second.progress.epoch == 3 and len(second.progress.history) == 3
    for (k, a), b in zip(full.state_dict().items(), resumed.state_dict().values()):
        assert torch.equal(a, b), k
    # a state from other settings is not resumed
    other = Trainer("posenet", {"norm": "batch"}, replace(cfg, lr=0.01), tiny_data(), seed=0, variant="a")
    other.fit(resume_path=state)
    assert len(other.progress.history) == 3 and other.progress.history[0] != second.progress.history[0]


def test_fp16_scales_the_loss_and_resumes_the_scale():
    # fp16 autocast is emulated (slow) on this CPU: one step of two images is enough here.
    cfg = replace(resolve_variant(PARAMS, "a")[2], precision="fp16", batch_size=2)
    trainer = Trainer("posenet", {"norm": "batch"}, cfg, tiny_data(), seed=0, variant="a")
    assert trainer.dtype == torch.float16 and trainer.scaler.is_enabled()
    trainer.train_samples = trainer.train_samples[:2]
    before = [p.detach().clone() for p in trainer.model.parameters()]
    trainer.run_epoch()
    scale, grown = trainer.scaler.get_scale(), trainer.scaler.state_dict()["_growth_tracker"]
    # the scaler saw the step: it was taken at the initial scale (one good step counted), or it
    # overflowed, was skipped and the scale backed off
    changed = any(not torch.equal(a, b) for a, b in zip(before, trainer.model.parameters()))
    assert (changed, scale, grown) in [(True, 2.0**16, 1), (False, 2.0**15, 0)]
    again = Trainer("posenet", {"norm": "batch"}, cfg, tiny_data(), seed=0, variant="a")
    again.load_state(trainer.state())
    assert again.scaler.get_scale() == scale
    fp32 = Trainer("posenet", {"norm": "batch"}, resolve_variant(PARAMS, "a")[2], tiny_data(), seed=0, variant="a")
    assert not fp32.scaler.is_enabled() and fp32.scaler.state_dict() == {}


def test_nan_loss_stops_with_a_clear_error():
    data = tiny_data()
    data.targets[0, 0] = float("nan")
    trainer = Trainer("posenet", {"norm": "batch"}, resolve_variant(PARAMS, "a")[2], data, seed=0, variant="a")
    with pytest.raises(PoseregError, match=r"train@a: loss became nan at epoch 1"):
        trainer.fit()


def test_pose_heads_start_at_the_training_mean_pose():
    data = tiny_data()
    data.targets[:, :3] += torch.tensor([5.0, -3.0, 2.0])  # far from the zero a fresh head outputs
    trainer = Trainer("posenet", {"norm": "batch"}, resolve_variant(PARAMS, "a")[2], data, seed=0, variant="a")
    trainer.model.eval()
    with torch.no_grad():
        out = trainer.model(to_input(data.images[:4]).contiguous(memory_format=torch.channels_last))
    q = data.targets[:, 3:].double().numpy()
    top = np.linalg.eigh(q.T @ q)[1][:, -1]  # the chordal mean, up to sign
    for pose in [out["pose"], *(aux for _, aux in out["aux"])]:
        assert pose[:, :3].numpy() == pytest.approx(data.targets[:, :3].mean(0).expand(4, 3).numpy(), abs=0.3)
        got = torch.nn.functional.normalize(pose[:, 3:].double(), dim=1).numpy()
        assert np.abs(got @ top) == pytest.approx(np.ones(4), abs=0.01)  # a zero-bias head: about 0.5


def test_random_crops_train_and_centre_crops_test():
    data = tiny_data()  # 32 px images
    cfg = replace(resolve_variant(PARAMS, "a")[2], image_size=24, random_crop=8)
    trainer = Trainer("posenet", {"norm": "batch"}, cfg, data, seed=0, variant="a")
    rows = trainer.train_samples[:6]
    _, x, _, _ = trainer.batches.tensors(rows, train=True)
    _, x_test, _, _ = trainer.batches.tensors(rows, train=False)
    assert x.shape[-2:] == x_test.shape[-2:] == (24, 24)
    full = to_input(data.images[rows[:, 0]])
    assert torch.equal(x_test, full[..., 4:28, 4:28])
    # each training image is some 24 x 24 window of its 32 x 32 original, not all the centre one
    found = [[(t, left) for t in range(9) for left in range(9)
              if torch.equal(x[i], full[i, :, t : t + 24, left : left + 24])]
             for i in range(len(rows))]
    assert all(found) and any(f != [(4, 4)] for f in found)


def test_pixels_enter_centred_and_a_model_file_records_how(tmp_path):
    from posereg.data import PIXELS
    from posereg.inference import load_checkpoint
    from posereg.training import checkpoint

    x = to_input(torch.tensor([[0, 64, 128, 255]], dtype=torch.uint8))
    assert x.numpy()[0] == pytest.approx([(v / 255 - 0.5) / 0.25 for v in (0, 64, 128, 255)], abs=1e-6)
    arch, options, cfg = resolve_variant(PARAMS, "a")
    model = Trainer(arch, options, cfg, tiny_data(), seed=0, variant="a").model
    extra = {"in_channels": 3, "image_size": 32, "stats": {}, "pixels": PIXELS}
    torch.save(checkpoint(model, "a", arch, options, cfg, extra), tmp_path / "ok.pt")
    assert load_checkpoint(tmp_path / "ok.pt", "a")[1]["pixels"] == PIXELS
    # a model trained on [0, 1] pixels (before centring) would predict garbage: refused, by name
    torch.save(checkpoint(model, "a", arch, options, cfg, {**extra, "pixels": None}), tmp_path / "old.pt")
    with pytest.raises(PoseregError, match=r"old.pt: trained on pixels scaled as"):
        load_checkpoint(tmp_path / "old.pt", "a")


def test_quaternion_targets_are_signed_towards_the_training_mean():
    """A capture turned ~180 degrees from the identity: targets leave the trainer continuous, inputs untouched."""
    data = tiny_data()
    theta = np.radians(np.linspace(150, 210, len(data.targets)))
    q = np.stack([np.cos(theta / 2), np.zeros_like(theta), np.zeros_like(theta), np.sin(theta / 2)], axis=1)
    data.targets[:, 3:] = torch.from_numpy(np.where(q[:, :1] < 0, -q, q)).float()  # stored as qw >= 0
    before = data.targets.clone()
    trainer = Trainer("posenet", {"norm": "batch"}, resolve_variant(PARAMS, "a")[2], data, seed=0, variant="a")
    assert torch.equal(data.targets, before)
    side = torch.sign(trainer.targets[0, 6])  # their mean is (0, 0, 0, +-1): all on one side of it
    assert (trainer.targets[:, 6] * side > 0.95).all()
    assert torch.allclose(trainer.targets[:, :3], before[:, :3])
    # the heads start at that mean, inside the aligned hemisphere
    from posereg.inference import predict_standardized

    out = predict_standardized(trainer.model.eval(), data.images[:4], np.zeros(4, dtype=int))
    assert (out[:, 6] * side.item() > 0.5).all()


def test_a_depth_model_on_a_capture_without_depth_trains_on_the_pose_alone(caplog):
    cfg = replace(resolve_variant(PARAMS, "a")[2], depth_weight=1.0, epochs=1)
    with caplog.at_level("WARNING"):
        trainer = Trainer("spaceynet_v1", {"base_width": 4}, cfg, tiny_data(), seed=0, variant="s")
    assert "no depth maps; depth_weight 1 ignored" in caplog.text
    trainer.fit()
    assert trainer.summary()["depth_loss"] == "skipped: no depth maps" and trainer.summary()["steps"] > 0


def test_resolved_settings_round_trip_through_their_file(tmp_path):
    from posereg import io
    from posereg.training import read_variant_settings
    from posereg.variants import variant_settings

    resolved = resolve_variant(PARAMS, "b")
    io.write_json(variant_settings(*resolved), tmp_path / "b.json")
    assert read_variant_settings(tmp_path / "b.json") == resolved
    assert resolved[2].loss == "l1" and resolved[2].epochs == 3  # the variant's own keys won
    io.write_json({"arch": "posenet"}, tmp_path / "old.json")
    with pytest.raises(PoseregError, match="old.json: not a variant settings file"):
        read_variant_settings(tmp_path / "old.json")


def mapped_from_a_deleted_file(tensor: torch.Tensor) -> bool:
    """Whether the tensor's memory is a mapping of an unlinked file (/proc/self/maps), not the heap."""
    ptr = tensor.untyped_storage().data_ptr()
    for line in open("/proc/self/maps"):
        fields = line.split()
        lo, hi = (int(x, 16) for x in fields[0].split("-"))
        if lo <= ptr < hi:
            return len(fields) > 5 and fields[-1] == "(deleted)"
    return False


def test_images_over_the_memory_budget_are_memory_mapped_and_train_alike(tmp_path):
    """train.images_in_memory_mib: a set larger than the budget decodes into a memory-mapped file; the bytes,
    hence the batches and the trained weights, are those of the set held in memory."""
    import cv2

    from posereg.data import load_images

    rng = np.random.default_rng(0)
    names = [f"{i:03d}.png" for i in range(12)]
    for name in names:
        cv2.imwrite(str(tmp_path / name), rng.integers(0, 256, (40, 48, 3), dtype=np.uint8))
    held = load_images(tmp_path, names, 32, max_mib=1.0)  # 12 x 3 x 32 x 32 bytes = 36 KiB: in memory
    mapped = load_images(tmp_path, names, 32, max_mib=0.01)
    assert not mapped_from_a_deleted_file(held) and mapped_from_a_deleted_file(mapped)
    assert torch.equal(held, mapped) and mapped.shape == (12, 3, 32, 32)
    targets = tiny_data().targets
    cfg = resolve_variant(PARAMS, "a")[2]
    weights = [Trainer("posenet", {"norm": "batch"}, cfg, TrainData(images, targets, np.zeros(12, dtype=int)),
                       seed=0, variant="a").fit().state_dict() for images in (held, mapped)]
    for (k, a), b in zip(weights[0].items(), weights[1].values()):
        assert torch.equal(a, b), k


def test_a_batch_in_pieces_takes_the_same_step():
    """train.micro_batch_size: a batch of 6 in pieces of 4 and 2 (unequal shares), the depth term weighted by each
    piece's valid pixels (holes planted in one piece only): the same gradients as the whole batch, float order
    aside; the loss it reports is the batch's. Refused with batch norm, in one line naming the variant's key."""
    data = tiny_data()
    g = torch.Generator().manual_seed(1)
    depth = torch.rand(12, 1, 32, 32, generator=g) * 0.5 + 0.1
    depth[:2, :, :, :20] = 0.0  # holes: the first piece has fewer valid pixels than its share of samples
    data = TrainData(data.images, data.targets, data.groups, depth=depth)
    cfg = replace(resolve_variant(PARAMS, "a")[2], batch_size=6, epochs=1, depth_weight=1.0)
    options = {"base_width": 4, "dropout": 0.0}  # no random draws: the pieces see what the whole batch sees

    def step(micro):
        trainer = Trainer("spaceynet_v1", options, replace(cfg, micro_batch_size=micro), data, seed=0, variant="s")
        loss, parts = trainer.train_step(np.arange(6))
        return float(loss), [p.grad.clone() for p in trainer.model.parameters() if p.grad is not None]

    whole_loss, whole = step(None)
    piece_loss, pieces = step(4)
    assert len(whole) == len(pieces) > 10 and any(g.abs().sum() > 0 for g in whole)
    for a, b in zip(whole, pieces):
        torch.testing.assert_close(b, a, rtol=1e-4, atol=1e-7)
    assert piece_loss == pytest.approx(whole_loss, rel=1e-5)
    with pytest.raises(PoseregError, match=r"^models\.a\.micro_batch_size: posenet cannot train in pieces \(it has "
                                           r"batch norm, whose statistics are the whole batch's\); expected null, got 2$"):
        Trainer("posenet", {"norm": "batch"}, replace(cfg, micro_batch_size=2), tiny_data(), seed=0, variant="a")
