"""The machine's own speed, printed beside the benchmarks so that a slow hour can be told from a slow change."""

from __future__ import annotations

import statistics
import time

import torch


def matmul_gflops(n: int = 1024, dtype: torch.dtype = torch.float32, runs: int = 30) -> float:
    """GFLOP/s of an n x n matmul in ``dtype`` on torch's default threads: the median of ``runs`` after a warm-up."""
    a, b = torch.randn(n, n).to(dtype), torch.randn(n, n).to(dtype)
    torch.mm(a, b)
    times = []
    for _ in range(runs):
        t = time.perf_counter()
        torch.mm(a, b)
        times.append(time.perf_counter() - t)
    return 2 * n**3 / statistics.median(times) / 1e9
