"""Training one model variant: resolve its settings, fit it, save weights with their config.

A variant in ``models:`` names its ``arch`` and may override any shared ``train:`` key or
the top-level ``loss``; every other key is an architecture option passed to
:func:`posereg.models.create_model`.

Training resumes: after every epoch the full state (weights, optimiser, random generators,
history) is written atomically to ``resume_path``; a run started again with the same
settings and data continues from there and ends with the same weights as an uninterrupted one.
"""

from __future__ import annotations

import copy
import hashlib
import json
import logging
import math
import os
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch
import torch.distributed as dist

from posereg import environment, io
from posereg.data import centre_crop, load_depths, load_images, pose_targets, random_crops, to_input, windows
from posereg.errors import PoseregError
from posereg.losses import PoseLoss, ReprojectionTargets, depth_loss
from posereg.models import check_options, create_model, input_size_problem, sized
from posereg.models.layers import scale_heads, start_at
from posereg.poses import PoseStats
from posereg.settings import TrainConfig, variant_names
from posereg.stage import atomic_file
from posereg.targets import PoseTarget
from posereg.variants import check, resolve_settings

log = logging.getLogger("posereg.training")

def resolve_variant(params: dict, name: str) -> tuple[str, dict, TrainConfig]:
    """(arch, architecture options, training config) of the variant ``name`` in params.yaml
    (:func:`posereg.variants.resolve_settings`), once its architecture takes its image size."""
    arch, options, cfg = resolve_settings(params, name)
    if "input_size" in options:
        raise PoseregError(f"models.{name}.input_size: the network's input is the variant's image_size "
                           f"({cfg.image_size} px: train.image_size or models.{name}.image_size); remove input_size")
    problem = input_size_problem(arch, options, cfg.image_size)
    if problem:
        raise PoseregError(f"models.{name}.image_size: {cfg.image_size} px does not suit {arch}; "
                           f"expected {problem}")
    options = sized(arch, options, cfg.image_size)
    check_options(name, arch, options)
    return arch, options, cfg


def check_run(params: dict) -> dict[str, tuple[str, dict, TrainConfig]]:
    """Every check of ``params`` (:func:`posereg.variants.check`), then each variant's architecture options and
    input size: what the sources stage runs before any other stage writes anything. Each variant resolved."""
    check(params)
    return {name: resolve_variant(params, name) for name in variant_names(params)}


def read_variant_settings(path: str | Path) -> tuple[str, dict, TrainConfig]:
    """(arch, options, training config) from a file of :func:`variant_settings`."""
    entry = io.read_json(path)
    try:
        return entry["arch"], dict(entry["options"]), TrainConfig(**entry["train"])
    except (KeyError, TypeError) as exc:
        raise PoseregError(f"{path}: not a variant settings file of this version ({exc}); "
                           "expected the output of stages/variants.py") from None


def pick_device(name: str, distributed: bool = False) -> torch.device:
    if name == "cuda" and not torch.cuda.is_available():
        raise PoseregError("train.device: 'cuda' asked for, but no CUDA device is available; use 'auto' or 'cpu'")
    if name == "auto":
        name = "cuda" if torch.cuda.is_available() else "cpu"
    if name == "cuda" and distributed:
        return torch.device("cuda", int(os.environ.get("LOCAL_RANK", 0)))
    return torch.device(name)


def distributed_rank() -> tuple[int, int]:
    """(rank, world size) of this process; (0, 1) unless launched by torchrun."""
    if dist.is_available() and dist.is_initialized():
        return dist.get_rank(), dist.get_world_size()
    return 0, 1


def init_distributed() -> None:
    """Join the process group when launched by torchrun (gloo on CPU, NCCL on CUDA)."""
    if int(os.environ.get("WORLD_SIZE", "1")) > 1 and not dist.is_initialized():
        backend = "nccl" if torch.cuda.is_available() else "gloo"
        if backend == "nccl":
            torch.cuda.set_device(int(os.environ.get("LOCAL_RANK", 0)))
        dist.init_process_group(backend)


def mean_over_ranks(value: torch.Tensor, world: int) -> float:
    if world > 1:
        value = value.clone()
        dist.all_reduce(value)
        value /= world
    return value.item()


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
    if precision == "fp16":
        return torch.float16
    if device.type == "cuda":
        return torch.bfloat16 if torch.cuda.is_bf16_supported() else torch.float16
    return torch.bfloat16 if cpu_has_bf16() else None


def deterministic_mode() -> None:
    os.environ.setdefault("CUBLAS_WORKSPACE_CONFIG", ":4096:8")
    torch.use_deterministic_algorithms(True, warn_only=True)
    # Deterministic mode also fills every new tensor with NaN, a debugging aid that costs ~5-8 % of a
    # small-batch CPU step; no op here reads memory it did not write, so results do not change.
    torch.utils.deterministic.fill_uninitialized_memory = False


def seed_everything(seed: int, threads: int) -> None:
    torch.manual_seed(seed)
    np.random.seed(seed % 2**32)
    deterministic_mode()
    if threads:
        torch.set_num_threads(threads)


def build_optimizer(params: list[dict], cfg: TrainConfig) -> torch.optim.Optimizer:
    """The optimisers of the SpaceYNet thesis's Table 5.1; ``params`` are groups, those with ``no_decay`` skip weight decay."""
    groups = [{"params": g["params"], "weight_decay": 0.0 if g.get("no_decay") else cfg.weight_decay} for g in params]
    # One fused kernel over all parameters (CPU and CUDA) where torch has one, else the multi-tensor path.
    if cfg.optimizer in ("adam", "amsgrad"):
        return torch.optim.Adam(groups, lr=cfg.lr, amsgrad=cfg.optimizer == "amsgrad", fused=True)
    if cfg.optimizer == "sgd":
        return torch.optim.SGD(groups, lr=cfg.lr, momentum=0.9, nesterov=True, fused=True)
    if cfg.optimizer == "adadelta":
        return torch.optim.Adadelta(groups, lr=cfg.lr, foreach=True)
    return torch.optim.RMSprop(groups, lr=cfg.lr, foreach=True)


def learning_rate(cfg: TrainConfig, step: int, epoch: int, total_steps: int = 1) -> float:
    """The learning rate of optimiser step ``step`` (0-based) in ``epoch`` of a run of ``total_steps``.

    ``exponential``: a = a0 * k^(t/T) per step (the ultrasound PoseNet thesis, Table 3.1); ``step``:
    x k every step_epochs; ``cosine``: half a cosine from lr to 0 over the run; ``time``: Keras'
    time-based decay lr / (1 + k * t) per step (the SpaceYNet thesis, §5.1.1; its k = lr / epochs);
    ``piecewise``: each [epochs, lr] of lr_steps in turn, the last lr after them (the PoseCap thesis,
    Table A.2; lr itself unused). A linear warm-up over the first ``warmup_steps`` multiplies any
    schedule: an unnormalised deep net (PoseNet with LRN) trained from scratch at full rate kills
    most of its ReLUs in the first steps.
    """
    warm = min(1.0, (step + 1) / cfg.warmup_steps) if cfg.warmup_steps else 1.0
    if cfg.lr_schedule == "exponential":
        return warm * cfg.lr * cfg.lr_decay ** (step / cfg.decay_steps)
    if cfg.lr_schedule == "step":
        return warm * cfg.lr * cfg.lr_decay ** (epoch // cfg.step_epochs)
    if cfg.lr_schedule == "cosine":
        return warm * cfg.lr * 0.5 * (1 + math.cos(math.pi * min(step, total_steps) / max(total_steps, 1)))
    if cfg.lr_schedule == "time":
        return warm * cfg.lr / (1.0 + cfg.lr_decay * step)
    if cfg.lr_schedule == "piecewise":
        end = 0
        for epochs, lr in cfg.lr_steps:
            end += epochs
            if epoch < end:
                return warm * lr
        return warm * cfg.lr_steps[-1][1]
    return warm * cfg.lr


@dataclass
class TrainData:
    """What one variant trains on, all preloaded: decoding happens once, not per epoch."""

    images: torch.Tensor  # (N, C, H, W) uint8
    targets: torch.Tensor  # (N, 7) standardised position, unit quaternion (as stored; the trainer encodes them)
    groups: np.ndarray  # (N,) sequence id of each row, rows in sequence order within a group
    depth: torch.Tensor | None = None  # (N, 1, H, W) float in [0, 1], 0 = no depth
    reprojection: ReprojectionTargets | None = None
    stats: PoseStats | None = None  # how the positions were standardised (the orbit target needs real units)


def split_validation(n_samples: int, fraction: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Carve a seeded validation slice from the training samples (never from the test split)."""
    order = np.random.default_rng(seed + 1).permutation(n_samples)
    n_val = int(round(fraction * n_samples))
    if fraction and (n_val < 1 or n_val >= n_samples):
        raise PoseregError(f"train.validation_fraction: {fraction} of {n_samples} training samples leaves an empty side")
    return np.sort(order[n_val:]), np.sort(order[:n_val])


def fingerprint(cfg: TrainConfig, arch: str, options: dict, data: TrainData, seed: int) -> str:
    """Identifies a training run: a resume state is only used for the same settings and data.

    ``epochs`` is left out: nothing before the last epoch depends on it, so a run may be resumed
    with more epochs than it started with; nor do ``resume_every_s`` and ``images_in_memory_mib`` change
    the weights. The images are hashed a block of rows at a time (they may be memory-mapped).
    """
    unused = ("epochs", "resume_every_s", "images_in_memory_mib")
    settings = {k: v for k, v in asdict(cfg).items() if k not in unused}
    h = hashlib.sha256(json.dumps([settings, arch, options, seed], sort_keys=True, default=str).encode())
    for start in range(0, len(data.images), 256):
        h.update(data.images[start : start + 256].numpy().tobytes())
    h.update(data.targets.numpy().tobytes())
    return h.hexdigest()


def device_and_precision(cfg: TrainConfig, distributed: bool) -> tuple[torch.device, torch.dtype | None, torch.amp.GradScaler]:
    """Where and in what precision a run computes: (device, autocast dtype or None for fp32, loss scaler)."""
    device = pick_device(cfg.device, distributed)
    dtype = pick_dtype(cfg.precision, device)
    # fp16 (CUDA without bf16) needs its loss scaled against gradient underflow; bf16 does not.
    scaler = torch.amp.GradScaler(device.type, enabled=dtype == torch.float16)
    if device.type == "cuda":
        # Autotuning times the deterministic cuDNN algorithms and keeps the fastest; which one wins
        # can differ between runs, so it is off unless asked for (results then vary in the last bits).
        torch.backends.cudnn.benchmark = cfg.cudnn_benchmark
    return device, dtype, scaler


def clock(seconds: float) -> str:
    """``1:05`` for 65 s, ``1:02:05`` past an hour: the elapsed time and ETA of a training log line."""
    m, s = divmod(int(round(seconds)), 60)
    h, m = divmod(m, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"


def log_row(logger, row: dict) -> None:
    """One epoch's row of metrics to a dvclive ``logger``; nothing without one (ranks other than 0 get none)."""
    if logger is None:
        return
    for k, v in row.items():
        if k != "epoch":
            logger.log_metric(k, v)
    logger.next_step()


def encode_targets(target: str, data: TrainData, train_rows: np.ndarray) -> tuple[PoseTarget, torch.Tensor]:
    """The pose target ``target`` as the network regresses it, fitted on ``train_rows``, and every row so encoded.

    The rotation is e.g. the quaternion signed towards the training split's mean, or the ultrasound
    PoseNet thesis's Euler angles (:mod:`posereg.targets`).
    """
    positions, quats = data.targets[:, :3].double().numpy(), data.targets[:, 3:].double().numpy()
    fitted = PoseTarget.fit(target, quats[train_rows], positions[train_rows], data.stats)
    return fitted, torch.from_numpy(fitted.encode(positions, quats, data.stats)).to(data.targets.dtype)


def parameter_groups(model: torch.nn.Module, loss: torch.nn.Module) -> list[dict]:
    """The model's parameters, then the loss's own learnt weights (if any), which take no weight decay."""
    loss_params = list(loss.parameters())
    extra = [{"params": loss_params, "no_decay": True}] if loss_params else []
    return [{"params": list(model.parameters())}] + extra


@dataclass
class Progress:
    """How far a run has come: epochs and optimiser steps done, each epoch's row, the best validated weights."""

    epoch: int = 0
    step: int = 0
    history: list = field(default_factory=list)
    best_loss: float = math.inf
    best_model: dict | None = None  # a copy of the weights of the best validated epoch
    best_epoch: int = 0

    def record(self, row: dict, model: torch.nn.Module) -> None:
        """The row of the epoch just counted; ``model``'s weights kept if its validation loss is the best yet."""
        if "val/loss" in row and row["val/loss"] < self.best_loss:
            self.best_loss, self.best_model, self.best_epoch = row["val/loss"], copy.deepcopy(model.state_dict()), self.epoch
        row["epoch"] = self.epoch
        self.history.append(row)

    def state(self) -> dict:
        """As the resume state holds it (the history as JSON text)."""
        return {"epoch": self.epoch, "step": self.step, "history": json.dumps(self.history),
                "best_loss": self.best_loss, "best_model": self.best_model, "best_epoch": self.best_epoch}

    @classmethod
    def from_state(cls, state: dict) -> Progress:
        return cls(state["epoch"], state["step"], json.loads(state["history"]),
                   state["best_loss"], state["best_model"], state["best_epoch"])


def wrap_distributed(model: torch.nn.Module, device: torch.device, world: int) -> torch.nn.Module:
    """``model``, or under torchrun ``model`` in DistributedDataParallel, which averages the ranks' gradients."""
    if world == 1:
        return model
    return torch.nn.parallel.DistributedDataParallel(model, device_ids=[device.index] if device.type == "cuda" else None)


@dataclass
class Batches:
    """How a run's samples become batches: an epoch's batches of sample positions, a batch's tensors on the device."""

    data: TrainData
    targets: torch.Tensor  # (N, D) every row's target as the network regresses it
    window: int  # data rows a sample (consecutive frames of a sequence)
    with_depth: bool
    cfg: TrainConfig
    device: torch.device
    generator: torch.Generator  # the random crops' (the trainer's epoch order draws from it too)

    def of_epoch(self, order: np.ndarray) -> list[np.ndarray]:
        """One epoch's batches of sample positions; BatchNorm cannot train on a batch of one, so such a remainder is dropped."""
        batches = [order[s : s + self.cfg.batch_size] for s in range(0, len(order), self.cfg.batch_size)]
        if len(batches) > 1 and len(batches[-1]) == 1:
            batches.pop()
        return batches

    def tensors(self, samples: np.ndarray, train: bool = True):
        """Rows, inputs, targets and depth of ``samples``; random crops for training, centre crops otherwise."""
        idx = torch.from_numpy(samples)
        images = self.data.images[idx]  # (B, T, C, H, W) uint8
        depth = self.data.depth[idx if self.window > 1 else idx[:, 0]] if self.with_depth else None  # windows: (B, T, 1, H, W)
        size = self.cfg.image_size
        if self.cfg.random_crop and train:
            images, depth = random_crops(images, size, self.generator, depth)
        elif self.cfg.random_crop:
            images, depth = centre_crop(images, size), None if depth is None else centre_crop(depth, size)
        x = to_input(images).to(self.device)
        if self.window == 1:
            x = x[:, 0].contiguous(memory_format=torch.channels_last)
        y = self.targets[idx].to(self.device)
        return idx, x, y, None if depth is None else depth.to(self.device)


class Trainer:
    """Fits one variant on preloaded :class:`TrainData` with one training seed.

    It is built in a fixed order, as the seeded random draws need it (the model's initial weights
    come from torch's global generator): device and precision, the model, the training and
    validation samples, the encoded targets with every pose head started at their mean, the loss,
    the optimiser. :meth:`fit` then runs :meth:`run_epoch` (a :meth:`train_step` per batch) until
    ``epochs`` or early stopping, writing the resume state (:meth:`state`) as it goes.
    """

    def __init__(self, arch: str, options: dict, cfg: TrainConfig, data: TrainData, seed: int, variant: str = ""):
        seed_everything(seed, cfg.threads)
        self.arch, self.options, self.cfg, self.data, self.seed, self.variant = arch, options, cfg, data, seed, variant
        self.rank, self.world = distributed_rank()
        self.device, self.dtype, self.scaler = device_and_precision(cfg, self.world > 1)
        self.model = create_model(arch, **{**options, "in_channels": data.images.shape[1]}).to(self.device)
        self._check_pieces()
        self.window = int(getattr(self.model, "sequence_window", 1))
        self.wants_depth, self.depth_skipped = self._depth_use()
        # Channels-last convolutions (oneDNN's native layout); a sequence model makes the frames of its
        # (B, T, C, H, W) windows channels-last itself (models.layers.frames).
        self.model = self.model.to(memory_format=torch.channels_last)
        self.forward = wrap_distributed(self.model, self.device, self.world)
        self.train_samples, self.val_samples = self._samples()
        train_rows = np.unique(self.train_samples)
        self.pose_target, self.targets = encode_targets(cfg.target, data, train_rows)
        train_targets = self.targets[train_rows]
        # every pose head starts at the training split's mean pose (the chance prediction)
        start_at(self.model, torch.from_numpy(self.pose_target.start(train_targets.numpy())).float())
        # each output moves in steps in proportion to its target's spread (models.layers.PoseHead)
        scale_heads(self.model, torch.from_numpy(self.pose_target.spread(train_targets.numpy(), data.stats)))
        self.loss = PoseLoss(cfg.loss, cfg.beta, train_targets, data.reprojection,
                             mask=self.pose_target.element_mask(data.stats).tolist(),
                             range_floor=cfg.scaled_range_floor).to(self.device)
        self.optimizer = build_optimizer(parameter_groups(self.model, self.loss), cfg)
        self.generator = torch.Generator().manual_seed(seed)
        self.batches = Batches(data, self.targets, self.window, self.wants_depth, cfg, self.device, self.generator)
        self.total_steps = cfg.epochs * len(self.batches.of_epoch(np.arange(len(self.train_samples))))  # the cosine's length
        self.progress = Progress()

    # --- building ---------------------------------------------------------------------------------------------

    def _check_pieces(self) -> None:
        """``micro_batch_size`` gives the same step only where a batch's loss is a sum over its pieces: not with
        batch norm (its statistics are the whole batch's) or the reprojection loss (a mean over the batch's points)."""
        if self.cfg.micro_batch_size is None:
            return
        why = ("it has batch norm, whose statistics are the whole batch's"
               if any(isinstance(m, torch.nn.modules.batchnorm._BatchNorm) for m in self.model.modules())
               else "the reprojection loss is a mean over the whole batch's points" if self.cfg.loss == "reprojection"
               else None)
        if why:
            raise PoseregError(f"models.{self.variant}.micro_batch_size: {self.arch} cannot train in pieces ({why}); "
                               f"expected null, got {self.cfg.micro_batch_size}")

    def _depth_use(self) -> tuple[bool, bool]:
        """(whether the depth loss is trained, whether it was asked for but the capture has no depth maps)."""
        wants = bool(getattr(self.model, "predicts_depth", False)) and self.cfg.depth_weight > 0
        if wants and self.data.depth is None:  # e.g. an ultrasound or tracked capture: pose loss only, said once and recorded
            log.warning("train %s: %s predicts depth but the capture has no depth maps; depth_weight %g ignored, "
                        "pose loss only", self.variant, self.arch, self.cfg.depth_weight)
            return False, True
        return wants, False

    def _samples(self) -> tuple[np.ndarray, np.ndarray]:
        """(training, validation) samples: rows of ``window`` data rows, one frame or consecutive frames of a sequence."""
        samples = windows(self.data.groups, np.arange(len(self.data.images)), self.window)
        train, val = split_validation(len(samples), self.cfg.validation_fraction, self.seed)
        return samples[train], samples[val]

    # --- one step ---------------------------------------------------------------------------------------------

    def losses(self, samples: np.ndarray, train: bool = True) -> tuple[torch.Tensor, dict]:
        return self._loss_of(*self.batches.tensors(samples, train))

    def _loss_of(self, idx, x, y, depth, share: float = 1.0, depth_share: float = 1.0) -> tuple[torch.Tensor, dict]:
        """The loss of one batch, or of one piece of it: the pose terms (means over its samples) times ``share``,
        the depth term (a mean over its valid pixels) times ``depth_share``, so that the pieces' losses sum to
        the batch's (:meth:`train_step`)."""
        with torch.autocast(self.device.type, dtype=self.dtype or torch.float32, enabled=self.dtype is not None):
            out = self.forward(x)
        total, parts = self.loss(out["pose"], y, idx.to(self.device))
        for weight, aux in out.get("aux", []):
            total = total + weight * self.loss(aux, y, idx.to(self.device))[0]
        if share != 1.0:
            total = total * share
        if self.wants_depth:
            d = depth_loss(out["depth"], depth, depth > 0)  # the SpaceYNet thesis's Eq. 4.2 over pixels with depth
            parts["depth"] = d.item()
            total = total + self.cfg.depth_weight * (d if depth_share == 1.0 else depth_share * d)
        return total, parts

    def _pieces(self, samples: np.ndarray):
        """``samples`` (one rank's batch) as (tensors, share, depth share) pieces of at most ``micro_batch_size``."""
        tensors = self.batches.tensors(samples, True)
        n, size = len(samples), self.cfg.micro_batch_size or len(samples)
        if size >= n:
            return [(tensors, 1.0, 1.0)]
        depth = tensors[3]
        valid = float((depth > 0).sum()) if self.wants_depth else 0.0
        out = []
        for s in range(0, n, size):
            piece = tuple(t[s : s + size] if t is not None else None for t in tensors)
            share = len(piece[0]) / n
            out.append((piece, share, float((piece[3] > 0).sum()) / valid if valid else share))
        return out

    def train_step(self, batch: np.ndarray) -> tuple[float, dict]:
        """One optimiser step on ``batch`` (positions in the training samples): (loss, mean over ranks; its parts)."""
        for group in self.optimizer.param_groups:
            group["lr"] = learning_rate(self.cfg, self.progress.step, self.progress.epoch, self.total_steps)
        # Every rank draws the same global batch and trains on its own shard of it, in pieces of at most
        # micro_batch_size (each piece's backward before the next's forward: one piece's activations at a time).
        self.optimizer.zero_grad(set_to_none=True)
        loss, parts = 0.0, {}
        for tensors, share, depth_share in self._pieces(self.train_samples[batch[self.rank :: self.world]]):
            piece_loss, piece_parts = self._loss_of(*tensors, share=share, depth_share=depth_share)
            if not torch.isfinite(piece_loss):
                raise PoseregError(
                    f"train@{self.variant}: loss became {piece_loss.item()} at epoch {self.progress.epoch + 1} step "
                    f"{self.progress.step}; expected a finite loss (try a lower lr); the last good checkpoint is kept"
                )
            self.scaler.scale(piece_loss).backward()
            loss = loss + piece_loss.detach()
            parts = {k: parts.get(k, 0.0) + v * share for k, v in piece_parts.items()}
        self.scaler.step(self.optimizer)
        self.scaler.update()
        self.progress.step += 1
        return mean_over_ranks(loss.detach(), self.world), parts

    def done(self) -> bool:
        """Whether ``max_steps`` optimiser steps are done (a smoke run's cap; never without it)."""
        return self.cfg.max_steps is not None and self.progress.step >= self.cfg.max_steps

    # --- one epoch --------------------------------------------------------------------------------------------

    def run_epoch(self) -> dict:
        """One pass over the training samples in a seeded random order; the epoch's row of metrics."""
        self.model.train()
        order = torch.randperm(len(self.train_samples), generator=self.generator).numpy()
        totals, parts_sum = [], {}
        for b in self.batches.of_epoch(order):
            if self.done():
                break
            total, parts = self.train_step(b)
            totals.append(total)
            for k, v in parts.items():
                parts_sum.setdefault(k, []).append(v)
        row = {"train/loss": float(np.mean(totals)),
               "train/lr": learning_rate(self.cfg, self.progress.step - 1, self.progress.epoch, self.total_steps)}
        row.update({f"train/{k}": float(np.mean(v)) for k, v in parts_sum.items()})
        if len(self.val_samples):
            row["val/loss"] = self.validate()
        return row

    @torch.no_grad()
    def validate(self) -> float:
        self.model.eval()
        vals = [self.losses(self.val_samples[s : s + self.cfg.batch_size], train=False)[0].item()
                for s in range(0, len(self.val_samples), self.cfg.batch_size)]
        return float(np.mean(vals))

    # --- the run ----------------------------------------------------------------------------------------------

    def fit(self, logger=None, resume_path: Path | None = None) -> torch.nn.Module:
        """Train to ``epochs`` or early stopping; the model, with the best validated weights where it was validated.

        ``logger`` (a dvclive Live) gets each epoch's row; the run resumes from ``resume_path`` and writes it.
        """
        key = fingerprint(self.cfg, self.arch, self.options, self.data, self.seed)
        self._resume(resume_path, key)
        progress = self.progress
        for row in progress.history:  # replay what was logged before a resume
            log_row(logger, row)
        log.info("train %s: %s on %d samples (%d validation), %d epochs, %s, autocast %s", self.variant, self.arch,
                 len(self.train_samples), len(self.val_samples), self.cfg.epochs, self.device, self.dtype)
        saved = started = time.monotonic()
        first = progress.epoch  # epochs done before a resume do not count towards the rate
        while progress.epoch < self.cfg.epochs and not self.done():
            row = self.run_epoch()
            progress.epoch += 1
            progress.record(row, self.model)
            log_row(logger, row)
            elapsed = time.monotonic() - started
            # none to go once max_steps are done (a smoke run stops within its first epoch)
            eta = 0.0 if self.done() else elapsed / (progress.epoch - first) * (self.cfg.epochs - progress.epoch)
            log.info("train %s: epoch %d/%d %s, %s elapsed, %s to go", self.variant, progress.epoch, self.cfg.epochs,
                     " ".join(f"{k}={v:.4g}" for k, v in row.items() if k != "epoch"), clock(elapsed), clock(eta))
            # The full state is written after an epoch once resume_every_s have passed since the last
            # write (150 MB for PoseNet: 0.7 s, a sixth of a short epoch on a CPU); a kill loses at most that.
            due = time.monotonic() - saved >= self.cfg.resume_every_s
            if resume_path is not None and self.rank == 0 and due:
                with atomic_file(resume_path) as tmp:
                    torch.save({**self.state(), "fingerprint": key}, tmp)
                saved = time.monotonic()
            if self.cfg.patience and progress.epoch - progress.best_epoch >= self.cfg.patience:
                break  # early stopping: `patience` epochs without a better validation loss
        if progress.best_model is not None:  # keep the best validated weights
            self.model.load_state_dict(progress.best_model)
        return self.model

    def summary(self) -> dict:
        """What the run did and what it ran on: epochs, steps, beta, then the device, the precision and the
        threads actually used, the hardware and the torch version (the report's lineage)."""
        out = {"epochs_run": self.progress.epoch, "steps": self.progress.step, "beta": self.loss.beta,
               **self.ran_on()}
        if self.depth_skipped:
            out["depth_loss"] = "skipped: no depth maps"
        if self.progress.best_model is not None:
            out.update(best_epoch=self.progress.best_epoch, best_val_loss=self.progress.best_loss)
        return out

    def ran_on(self) -> dict:
        """The device, autocast precision, CPU threads, hardware name and torch version of this run."""
        name = torch.cuda.get_device_name(self.device) if self.device.type == "cuda" else environment.cpu_model()
        precision = {None: "fp32", torch.bfloat16: "bf16", torch.float16: "fp16"}[self.dtype]
        return {"device": self.device.type, "precision": precision, "threads": torch.get_num_threads(),
                "hardware": name, "torch": torch.__version__}

    # --- resume -----------------------------------------------------------------------------------------------

    def state(self) -> dict:
        """Everything a resumed run needs to end with the weights of an uninterrupted one."""
        return {
            "model": self.model.state_dict(), "loss": self.loss.state_dict(), "optimizer": self.optimizer.state_dict(),
            "scaler": self.scaler.state_dict(), "generator": self.generator.get_state(), "torch_rng": torch.get_rng_state(),
            **self.progress.state(),
        }

    def load_state(self, state: dict) -> None:
        self.model.load_state_dict(state["model"])
        self.loss.load_state_dict(state["loss"])
        self.optimizer.load_state_dict(state["optimizer"])
        if state.get("scaler"):  # empty where the scaler was off
            self.scaler.load_state_dict(state["scaler"])
        self.generator.set_state(state["generator"])
        torch.set_rng_state(state["torch_rng"])
        self.progress = Progress.from_state(state)

    def _resume(self, path: Path | None, key: str) -> None:
        """Continue from the state at ``path`` if it is of this run (fingerprint ``key``) and not past its epochs."""
        if path is None or not path.exists():
            return
        state = torch.load(path, map_location=self.device, weights_only=True)
        if state.get("fingerprint") == key and state["epoch"] <= self.cfg.epochs:
            self.load_state(state)
            log.info("train %s: resuming after epoch %d", self.variant, self.progress.epoch)


def checkpoint(model: torch.nn.Module, variant: str, arch: str, options: dict, cfg: TrainConfig, extra: dict) -> dict:
    """Weights plus everything needed to rebuild and use the model; loadable with weights_only=True."""
    return {
        "variant": variant, "arch": arch, "options": options, "train": asdict(cfg),
        "state_dict": {k: v.detach().cpu() for k, v in model.state_dict().items()}, **extra,
    }


def prepare_data(table, frames_dir: Path, labels_dir: Path, stats: dict, cfg: TrainConfig) -> TrainData:
    """Decode the training rows once: images, targets, sequences and, when asked for, depth and SfM points."""
    names = table["image"].tolist()
    data = TrainData(
        images=load_images(frames_dir / "frames", names, cfg.image_size + cfg.random_crop,
                           max_mib=cfg.images_in_memory_mib),
        targets=pose_targets(table),
        groups=table["sequence"].to_numpy(),
        stats=PoseStats.from_dict(stats),
    )
    if cfg.depth_weight > 0 and (frames_dir / "depth").is_dir():
        data.depth = load_depths(frames_dir / "depth", names, cfg.image_size + cfg.random_crop, cfg.depth_max_mm)
    if cfg.loss == "reprojection":
        from posereg.sfm import observed_points

        sfm_info = io.read_json(labels_dir / "sfm.json")
        if sfm_info.get("source") != "sfm":
            raise PoseregError(f"loss: 'reprojection' needs SfM labels, but {labels_dir / 'sfm.json'} says "
                               f"{sfm_info.get('source')!r}")
        points, mask = observed_points(labels_dir / "model", names, sfm_info.get("sim3"))
        data.reprojection = ReprojectionTargets(
            torch.from_numpy(points), torch.from_numpy(mask),
            torch.from_numpy(io.camera_matrix(io.read_camera(frames_dir / "camera.json"))),
            data.targets, torch.tensor(stats["mean"]), torch.tensor(stats["std"]),
        )
    return data
