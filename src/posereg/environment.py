"""What a number was computed on: the package versions and the hardware, for the report's lineage and each
training run's summary (dvclive/<variant>/seed<s>/metrics.json)."""

from __future__ import annotations

import os
import platform
from importlib import metadata
from pathlib import Path

PACKAGES = ("torch", "numpy", "pycolmap", "dvc", "dvclive", "opencv-python-headless", "pandas", "scipy",
            "matplotlib")


def cpu_model() -> str:
    """The CPU's model name from /proc/cpuinfo, else the platform's processor or architecture."""
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.exists():
        for line in cpuinfo.read_text(errors="replace").splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    return platform.processor() or platform.machine()


def versions(names: tuple[str, ...] = PACKAGES) -> dict[str, str]:
    """Each installed package's version (``not installed`` where it is not), and Python's."""
    out = {"python": platform.python_version()}
    for name in names:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def machine() -> dict[str, object]:
    """The machine this process runs on: operating system, CPU model and the cores this process may use."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return {"system": f"{platform.system()} {platform.release()}", "cpu": cpu_model(), "cores": cores}
