"""Command line: ``python -m posereg predict --model models/<variant>/seed<seed>/model.pt IMAGE...``."""

from __future__ import annotations

import argparse
import sys

from posereg.stage import run_stage


def _predict(args: argparse.Namespace) -> None:
    from posereg import io
    from posereg.inference import predict_images

    table = predict_images(args.model, args.images)
    if args.out:
        io.write_table(table, args.out)
    else:
        table.to_csv(sys.stdout, index=False, float_format=io.FLOAT_FORMAT, lineterminator="\n")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="posereg", description="posereg command line")
    sub = ap.add_subparsers(dest="command", required=True)
    predict = sub.add_parser("predict", help="poses, in real units, of new images")
    predict.add_argument("--model", required=True, help="a models/<variant>/seed<seed>/model.pt")
    predict.add_argument("--out", help="write a CSV here instead of printing it")
    predict.add_argument("images", nargs="+")
    args = ap.parse_args(argv)
    run_stage(lambda: _predict(args))


if __name__ == "__main__":
    main()
