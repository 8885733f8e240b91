"""The report's figures, one function each, written as PNG with matplotlib's Agg backend."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from posereg.metrics import AXES, yaw_deg  # noqa: E402

DPI = 90


def _save(fig, path: Path) -> None:
    fig.tight_layout()
    # No timestamps or software tag in the file, so the same data give the same bytes.
    fig.savefig(path, dpi=DPI, metadata={"Software": None})
    plt.close(fig)


def error_cdfs(methods, units: str, path: Path) -> None:
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    for m in methods:
        for ax, col in zip(axes, ("position_error", "rotation_error_deg")):
            err = np.sort(np.nan_to_num(m.predictions[col].to_numpy(float), nan=np.inf))
            frac = np.arange(1, len(err) + 1) / len(err)
            ax.step(err[np.isfinite(err)], frac[np.isfinite(err)], where="post", label=m.name)
    axes[0].set_xlabel(f"position error ({units})")
    axes[1].set_xlabel("rotation error (deg)")
    for ax in axes:
        ax.set_ylabel("fraction of test images")
        ax.set_xscale("symlog", linthresh=1e-2)
        ax.grid(alpha=0.3)
    axes[1].legend(fontsize=7)
    _save(fig, path)


def _axis_values(pred_or_ref: str, m) -> dict[str, np.ndarray]:
    p = m.predictions
    pos = p[[f"{pred_or_ref}_t{a}" for a in "xyz"]].to_numpy(float)
    q = p[[f"{pred_or_ref}_q{a}" for a in "wxyz"]].to_numpy(float)
    ok = np.isfinite(q).all(axis=1)
    yaw = np.full(len(p), np.nan)
    yaw[ok] = yaw_deg(q[ok])
    return {"x": pos[:, 0], "y": pos[:, 1], "z": pos[:, 2], "yaw": yaw}


def per_axis(methods, units: str, path: Path) -> None:
    """Seed 001 Fig 5.3: each axis along the test sequence, predictions against the reference."""
    fig, axes = plt.subplots(len(AXES), 1, figsize=(10, 2.0 * len(AXES)), sharex=True)
    ref = _axis_values("ref", methods[0])
    for ax, a in zip(axes, AXES):
        ax.plot(ref[a], "k-", lw=2, label="reference")
        for m in methods:
            ax.plot(_axis_values("pred", m)[a], ".-", lw=0.8, ms=3, label=m.name)
        ax.set_ylabel(f"{a} ({'deg' if a == 'yaw' else units})")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, ncol=4)
    axes[-1].set_xlabel("test image (sequence order)")
    _save(fig, path)


def top_view(methods, units: str, path: Path) -> None:
    """Seed 001 Fig 5.13: the trajectory seen from above."""
    fig, ax = plt.subplots(figsize=(6, 6))
    ref = methods[0].predictions
    ax.plot(ref["ref_tx"], ref["ref_ty"], "k.-", lw=2, label="reference")
    for m in methods:
        ax.plot(m.predictions["pred_tx"], m.predictions["pred_ty"], ".", ms=5, label=m.name)
    ax.set_xlabel(f"x ({units})")
    ax.set_ylabel(f"y ({units})")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    _save(fig, path)


def accumulated_error(methods, errors: dict, units: str, path: Path) -> None:
    """Seed 001 Fig 5.4: absolute error per axis summed along the test sequence."""
    fig, axes = plt.subplots(1, len(AXES), figsize=(12, 3))
    for ax, a in zip(axes, AXES):
        for m in methods:
            ax.plot(np.cumsum(np.nan_to_num(errors[m.name][a], nan=0.0, posinf=0.0)), label=m.name)
        ax.set_title(f"{a} ({'deg' if a == 'yaw' else units})")
        ax.set_xlabel("test image")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("accumulated |error|")
    axes[-1].legend(fontsize=7)
    _save(fig, path)


def training_curves(methods, path: Path) -> bool:
    with_curves = [m for m in methods if m.curves]
    if not with_curves:
        return False
    keys = sorted({k for m in with_curves for k in m.curves if not k.endswith("lr")})
    fig, axes = plt.subplots(1, len(keys), figsize=(5 * len(keys), 3.2), squeeze=False)
    for ax, key in zip(axes[0], keys):
        for m in with_curves:
            if key in m.curves:
                df = m.curves[key]
                ax.plot(df["step"] + 1, df[df.columns[-1]], label=m.name)
        ax.set_title(key)
        ax.set_xlabel("epoch")
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=7)
    _save(fig, path)
    return True


def depth_pairs(rows: list[tuple[str, np.ndarray, np.ndarray, np.ndarray]], path: Path) -> None:
    """Seed 001 Fig 5.5: input, ground-truth depth and predicted depth, one row per image."""
    fig, axes = plt.subplots(len(rows), 3, figsize=(9, 2.8 * len(rows)), squeeze=False)
    for (title, img, ref, pred), ax in zip(rows, axes):
        vmax = float(max(np.percentile(ref[ref > 0], 99) if (ref > 0).any() else 1.0, 1.0))
        ax[0].imshow(img, cmap="gray" if img.ndim == 2 else None)
        ax[1].imshow(ref, vmin=0, vmax=vmax, cmap="viridis")
        ax[2].imshow(pred, vmin=0, vmax=vmax, cmap="viridis")
        for a, t in zip(ax, (title, "ground truth (mm)", "predicted (mm)")):
            a.set_title(t, fontsize=8)
            a.axis("off")
    _save(fig, path)


def image_grid(images: list[tuple[str, np.ndarray]], path: Path, cols: int = 4) -> None:
    rows = int(np.ceil(len(images) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(2.4 * cols, 2.6 * rows), squeeze=False)
    for ax in axes.ravel():
        ax.axis("off")
    for ax, (title, img) in zip(axes.ravel(), images):
        ax.imshow(img, cmap="gray" if img.ndim == 2 else None)
        ax.set_title(title, fontsize=7)
    _save(fig, path)
