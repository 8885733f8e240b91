"""Feature visualisation (the PoseCap thesis §5.1.1): the input image that maximally activates a filter or
a capsule, found by regularised gradient ascent on the input (Erhan et al. 2009; Olah et al. 2017).

Regularisers: an L2 penalty on the image, random jitter each step and a Gaussian blur every few
steps, which keep the ascent from settling on high-frequency noise.
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F

from posereg.data import normalize_unit
from posereg.errors import PoseregError


class _Reached(Exception):
    """Stops a forward pass once the visualised layer's output is captured."""


def _activation(output, channel: int) -> torch.Tensor:
    if isinstance(output, (tuple, list)):
        output = output[0]
    if isinstance(output, dict):
        output = output["pose"]
    if output.ndim == 4:  # (B, C, H, W) feature maps: mean response of one filter
        if channel >= output.shape[1]:
            raise PoseregError(f"report.visualize: channel {channel} >= the layer's {output.shape[1]} channels")
        return output[:, channel].mean()
    if output.ndim == 3:  # (B, N, D) capsules: length of one capsule
        return output[:, channel % output.shape[1]].norm(dim=-1).mean()
    return output[:, channel % output.shape[1]].mean()


def maximize_activation(
    model: torch.nn.Module, layer: str, channel: int, size: int, in_channels: int = 3,
    steps: int = 64, lr: float = 0.05, l2: float = 1e-3, blur_every: int = 4, seed: int = 0,
) -> np.ndarray:
    """A (size, size[, 3]) uint8 image that maximises ``channel`` of the module named ``layer``."""
    try:
        module = model.get_submodule(layer)
    except AttributeError:
        names = [n for n, _ in model.named_modules() if n][:12]
        raise PoseregError(f"report.visualize: model has no layer {layer!r}; some of its layers: {names}") from None
    captured = {}

    def capture(_module, _inputs, out):
        captured["out"] = out
        raise _Reached  # the layers after this one cannot change its output: no need to run them

    handle = module.register_forward_hook(capture)
    model.eval()
    g = torch.Generator().manual_seed(seed)
    x = (0.5 + 0.01 * torch.randn(1, in_channels, size, size, generator=g)).requires_grad_(True)
    opt = torch.optim.Adam([x], lr=lr)
    kernel = torch.tensor([1.0, 2.0, 1.0]) / 4
    kernel = (kernel[:, None] * kernel[None, :]).expand(in_channels, 1, 3, 3)
    try:
        for step in range(steps):
            dx, dy = (int(v) for v in torch.randint(-2, 3, (2,), generator=g))
            try:
                model(normalize_unit(torch.roll(x, shifts=(dy, dx), dims=(2, 3))))
            except _Reached:
                pass
            loss = -_activation(captured["out"], channel) + l2 * (x - 0.5).square().sum()
            opt.zero_grad()
            loss.backward()
            opt.step()
            with torch.no_grad():
                if blur_every and (step + 1) % blur_every == 0:
                    x.copy_(F.conv2d(F.pad(x, (1, 1, 1, 1), mode="replicate"), kernel, groups=in_channels))
                x.clamp_(0, 1)
    finally:
        handle.remove()
    img = (x.detach()[0].permute(1, 2, 0).numpy() * 255).round().astype(np.uint8)
    return img[..., 0] if in_channels == 1 else img
