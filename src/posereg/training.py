"""Training one model variant: resolve its settings, fit it, save weights with their config.

A variant in ``models:`` names its ``arch`` and may override any shared ``train:`` key or
the top-level ``loss``; every other key is an architecture option passed to
:func:`posereg.models.create_model`.
"""

from __future__ import annotations

import logging
import math
import os
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch

from posereg.errors import PoseregError
from posereg.losses import LOSSES, pose_loss
from posereg.models import create_model
from posereg.params import Section

log = logging.getLogger("posereg.training")

OPTIMIZERS = ("adam", "sgd")
SCHEDULES = ("none", "exponential")
DEVICES = ("auto", "cpu", "cuda")
PRECISIONS = ("auto", "fp32", "bf16")


@dataclass(frozen=True)
class TrainConfig:
    loss: str
    beta: float
    optimizer: str
    lr: float
    weight_decay: float
    lr_schedule: str
    lr_decay: float
    decay_steps: int
    epochs: int
    batch_size: int
    image_size: int
    device: str
    precision: str
    threads: int


TRAIN_KEYS = set(TrainConfig.__dataclass_fields__)


def resolve_variant(params: dict, name: str) -> tuple[str, dict, TrainConfig]:
    """(arch, architecture options, training config) of the variant ``name`` in params.yaml."""
    models = Section.of(params, "models")
    if name not in models.data:
        raise PoseregError(f"models.{name}: unknown variant; expected one of {sorted(models.data)}")
    variant = models.section(name)
    arch = variant.get("arch")
    if not isinstance(arch, str):
        raise variant.fail("arch", arch, "an architecture name")
    shared = Section.of(params, "train")
    merged = Section({**shared.data, "loss": params.get("loss"), **{k: v for k, v in variant.data.items() if k in TRAIN_KEYS}},
                     f"models.{name}")
    cfg = TrainConfig(
        loss=merged.choice("loss", LOSSES),
        beta=merged.number("beta", 1.0, min=0.0),
        optimizer=merged.choice("optimizer", OPTIMIZERS),
        lr=merged.number("lr", min=0.0, exclusive=True),
        weight_decay=merged.number("weight_decay", 0.0, min=0.0),
        lr_schedule=merged.choice("lr_schedule", SCHEDULES, "none"),
        lr_decay=merged.number("lr_decay", 1.0, min=0.0, max=1.0),
        decay_steps=merged.integer("decay_steps", 1, min=1),
        epochs=merged.integer("epochs", min=1),
        batch_size=merged.integer("batch_size", min=1),
        image_size=merged.integer("image_size", min=32),
        device=merged.choice("device", DEVICES, "auto"),
        precision=merged.choice("precision", PRECISIONS, "auto"),
        threads=merged.integer("threads", 0, min=0),
    )
    options = {k: v for k, v in variant.data.items() if k not in TRAIN_KEYS and k != "arch"}
    return arch, options, cfg


def pick_device(name: str) -> torch.device:
    if name == "cuda" and not torch.cuda.is_available():
        raise PoseregError("train.device: 'cuda' asked for, but no CUDA device is available; use 'auto' or 'cpu'")
    if name == "auto":
        name = "cuda" if torch.cuda.is_available() else "cpu"
    return torch.device(name)


def cpu_has_bf16() -> bool:
    try:
        flags = Path("/proc/cpuinfo").read_text()
    except OSError:
        return False
    return "amx_bf16" in flags or "avx512_bf16" in flags


def pick_dtype(precision: str, device: torch.device) -> torch.dtype | None:
    """The autocast dtype, or None for plain fp32."""
    if precision == "fp32":
        return None
    if precision == "bf16":
        return torch.bfloat16
    if device.type == "cuda":
        return torch.bfloat16 if torch.cuda.is_bf16_supported() else torch.float16
    return torch.bfloat16 if cpu_has_bf16() else None


def seed_everything(seed: int, threads: int = 0) -> None:
    torch.manual_seed(seed)
    np.random.seed(seed % 2**32)
    torch.use_deterministic_algorithms(True, warn_only=True)
    os.environ.setdefault("CUBLAS_WORKSPACE_CONFIG", ":4096:8")
    if threads:
        torch.set_num_threads(threads)


def build_optimizer(model: torch.nn.Module, cfg: TrainConfig) -> torch.optim.Optimizer:
    if cfg.optimizer == "adam":
        return torch.optim.Adam(model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    return torch.optim.SGD(model.parameters(), lr=cfg.lr, momentum=0.9, nesterov=True, weight_decay=cfg.weight_decay)


def learning_rate(cfg: TrainConfig, step: int) -> float:
    """Seed 000 Table 3.1: exponential decay a = a0 * k^(t/T)."""
    if cfg.lr_schedule == "exponential":
        return cfg.lr * cfg.lr_decay ** (step / cfg.decay_steps)
    return cfg.lr


def total_loss(out: dict, target: torch.Tensor, cfg: TrainConfig) -> torch.Tensor:
    loss = pose_loss(out["pose"], target, cfg.loss, cfg.beta)
    for weight, aux in out.get("aux", []):
        loss = loss + weight * pose_loss(aux, target, cfg.loss, cfg.beta)
    return loss


def train_model(
    arch: str, options: dict, cfg: TrainConfig, images: torch.Tensor, targets: torch.Tensor,
    seed: int, logger=None, variant: str = "",
) -> torch.nn.Module:
    """Fit a freshly built model on uint8 ``images`` (N, C, H, W) and ``targets`` (N, 7)."""
    from posereg.data import to_input

    seed_everything(seed, cfg.threads)
    device = pick_device(cfg.device)
    dtype = pick_dtype(cfg.precision, device)
    model = create_model(arch, **{**options, "in_channels": images.shape[1]}).to(device)
    memory_format = torch.channels_last if images.ndim == 4 else torch.contiguous_format
    model = model.to(memory_format=memory_format)
    optimizer = build_optimizer(model, cfg)
    generator = torch.Generator().manual_seed(seed)
    n = len(images)
    # BatchNorm cannot train on a batch of one; drop such a remainder batch.
    drop_last = n % cfg.batch_size == 1 and n > 1
    step = 0
    log.info("train %s: %s on %d images, %d epochs, device %s, autocast %s", variant, arch, n, cfg.epochs, device, dtype)
    for epoch in range(cfg.epochs):
        model.train()
        order = torch.randperm(n, generator=generator)
        losses = []
        for start in range(0, n, cfg.batch_size):
            idx = order[start : start + cfg.batch_size]
            if drop_last and len(idx) == 1:
                continue
            x = to_input(images[idx]).to(device, memory_format=memory_format)
            y = targets[idx].to(device)
            for group in optimizer.param_groups:
                group["lr"] = learning_rate(cfg, step)
            with torch.autocast(device.type, dtype=dtype or torch.float32, enabled=dtype is not None):
                out = model(x)
            loss = total_loss(out, y, cfg)
            if not torch.isfinite(loss):
                raise PoseregError(
                    f"train@{variant}: loss became {loss.item()} at epoch {epoch + 1} step {step}; "
                    "expected a finite loss (try a lower lr)"
                )
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()
            losses.append(loss.item())
            step += 1
        epoch_loss = float(np.mean(losses)) if losses else math.nan
        log.info("train %s: epoch %d/%d loss %.4f", variant, epoch + 1, cfg.epochs, epoch_loss)
        if logger is not None:
            logger.log_metric("train/loss", epoch_loss)
            logger.log_metric("train/lr", learning_rate(cfg, step))
            logger.next_step()
    return model


def checkpoint(model: torch.nn.Module, variant: str, arch: str, options: dict, cfg: TrainConfig, extra: dict) -> dict:
    """Weights plus everything needed to rebuild and use the model; loadable with weights_only=True."""
    return {
        "variant": variant, "arch": arch, "options": options, "train": asdict(cfg),
        "state_dict": {k: v.detach().cpu() for k, v in model.state_dict().items()}, **extra,
    }
