"""Run by tests/test_ddp.py under torchrun (or alone): train a tiny model, rank 0 saves its weights."""

import sys
from dataclasses import replace

import torch

from test_training import PARAMS, tiny_data

from posereg.training import Trainer, init_distributed, resolve_variant


def make_trainer() -> Trainer:
    cfg = replace(resolve_variant(PARAMS, "a")[2], optimizer="sgd", lr=1e-3, epochs=2, batch_size=4)
    options = {"norm": "lrn", "dropout": 0.0, "aux_dropout": 0.0}  # no dropout: ranks draw different masks
    return Trainer("posenet", options, cfg, tiny_data(8), seed=0, variant="a")


def main(out: str) -> None:
    init_distributed()
    torch.set_num_threads(1)
    trainer = make_trainer()
    model = trainer.fit()
    if trainer.rank == 0:
        torch.save({k: v.detach().clone() for k, v in model.state_dict().items()}, out)


if __name__ == "__main__":
    main(sys.argv[1])
