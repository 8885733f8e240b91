"""Variant resolution, schedules, early stopping and resume, on real training steps."""

from dataclasses import replace

import numpy as np
import pytest
import torch

from posereg.errors import PoseregError
from posereg.training import TrainData, Trainer, learning_rate, resolve_variant

PARAMS = {
    "seed": 0,
    "loss": "l2",
    "train": {"optimizer": "adam", "lr": 1e-3, "epochs": 2, "batch_size": 4, "image_size": 32,
              "precision": "fp32", "threads": 1},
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
    ],
)
def test_bad_settings_name_the_key(patch, message):
    with pytest.raises(PoseregError, match=message):
        resolve_variant({**PARAMS, **patch}, "a")


def test_unknown_variant():
    with pytest.raises(PoseregError, match=r"models.c: unknown variant"):
        resolve_variant(PARAMS, "c")


def test_schedules():
    cfg = resolve_variant(PARAMS, "a")[2]
    exp = replace(cfg, lr_schedule="exponential", lr=0.1, lr_decay=0.5, decay_steps=10)
    assert learning_rate(exp, 20, 0) == pytest.approx(0.025)
    step = replace(cfg, lr_schedule="step", lr=0.1, lr_decay=0.1, step_epochs=2)
    assert [learning_rate(step, 0, e) for e in (0, 1, 2, 4)] == pytest.approx([0.1, 0.1, 0.01, 0.001])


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
    assert np.isfinite(trainer.history[-1]["train/loss"])


def test_early_stopping_judges_a_validation_slice_of_the_training_split():
    cfg = replace(resolve_variant(PARAMS, "a")[2], epochs=6, validation_fraction=0.25, patience=1, lr=0.05)
    trainer = Trainer("posenet", {"norm": "batch"}, cfg, tiny_data(), seed=0, variant="a")
    assert len(trainer.val_samples) == 3 and len(trainer.train_samples) == 9
    assert set(trainer.val_samples.ravel()).isdisjoint(trainer.train_samples.ravel())
    trainer.fit()
    vals = [r["val/loss"] for r in trainer.history]
    best = int(np.argmin(vals)) + 1
    assert trainer.summary()["best_epoch"] == best
    # stopped `patience` epochs after the best one, or ran out of epochs
    assert trainer.epoch == min(6, best + 1)


def test_resume_ends_with_the_same_weights(tmp_path):
    cfg = replace(resolve_variant(PARAMS, "a")[2], epochs=3)
    full = Trainer("posenet", {"norm": "batch"}, cfg, tiny_data(), seed=0, variant="a").fit()
    state = tmp_path / "a.pt"
    # stopped after one epoch, as if killed; then a fresh trainer resumes from the saved state
    Trainer("posenet", {"norm": "batch"}, replace(cfg, epochs=1), tiny_data(), seed=0, variant="a").fit(resume_path=state)
    second = Trainer("posenet", {"norm": "batch"}, cfg, tiny_data(), seed=0, variant="a")
    resumed = second.fit(resume_path=state)
    assert second.epoch == 3 and len(second.history) == 3
    for (k, a), b in zip(full.state_dict().items(), resumed.state_dict().values()):
        assert torch.equal(a, b), k
    # a state from other settings is not resumed
    other = Trainer("posenet", {"norm": "batch"}, replace(cfg, lr=0.01), tiny_data(), seed=0, variant="a")
    other.fit(resume_path=state)
    assert len(other.history) == 3 and other.history[0] != second.history[0]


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
