"""Two gloo processes under torchrun train the same weights as one process on the combined batch."""

import os
import subprocess
import sys
from pathlib import Path

import torch

HERE = Path(__file__).resolve().parent


def test_two_gloo_ranks_match_single_process(tmp_path):
    env = dict(os.environ, PYTHONPATH=f"{HERE}{os.pathsep}{os.environ.get('PYTHONPATH', '')}", OMP_NUM_THREADS="1")
    single, ddp = tmp_path / "single.pt", tmp_path / "ddp.pt"
    subprocess.run([sys.executable, str(HERE / "ddp_worker.py"), str(single)], env=env, check=True, timeout=300)
    proc = subprocess.run(
        [sys.executable, "-m", "torch.distributed.run", "--nproc_per_node", "2", "--master_port", "29533",
         str(HERE / "ddp_worker.py"), str(ddp)],
        env=env, capture_output=True, text=True, timeout=300,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    a, b = torch.load(single, weights_only=True), torch.load(ddp, weights_only=True)
    assert a.keys() == b.keys()
    for k in a:
        assert torch.allclose(a[k].float(), b[k].float(), atol=1e-5, rtol=1e-4), k
    # and training really moved the weights, so the agreement is not that of two untouched models
    sys.path.insert(0, str(HERE))
    from ddp_worker import make_trainer

    init = make_trainer().model.state_dict()
    assert max((a[k].float() - init[k].float()).abs().max().item() for k in a) > 1e-4
