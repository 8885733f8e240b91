"""Command line.

``python -m posereg predict --model models/<variant>/seed<seed>/model.pt IMAGE...``: poses of new images.
``python -m posereg protocol ultrasound_posenet [--paper [--smoke]] [--dry-run] [-S key=value ...]``: a thesis protocol as
a DVC experiment.
``python -m posereg repro [--jobs J] [dvc repro's arguments]``: ``dvc repro`` with each stage numbered (k of N) and
timed, J independent stages at a time (default: the cores over train.threads).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from posereg.errors import PoseregError
from posereg.stage import run_stage


def _predict(args: argparse.Namespace) -> None:
    from posereg import io
    from posereg.inference import predict_images

    if args.out and not Path(args.out).resolve().parent.is_dir():
        raise PoseregError(f"--out {args.out}: no folder {Path(args.out).resolve().parent}; expected an existing "
                           "folder to write the CSV in")
    table = predict_images(args.model, args.images)
    if args.out:
        io.write_table(table, args.out)
    else:
        table.to_csv(sys.stdout, index=False, float_format=io.FLOAT_FORMAT, lineterminator="\n")


def _protocol(args: argparse.Namespace) -> None:
    import shlex
    import subprocess

    from posereg.progress import default_jobs, repro, variant_threads
    from posereg.protocols import experiment_command, plan, settings_table
    from posereg.published import thesis_title

    root = Path(args.params).resolve().parent
    ready = plan(root, args.name, Path(args.params), args.paper, args.set, args.smoke)
    scale = (" --paper" if args.paper else "") + (" --smoke" if args.smoke else "")
    print(f"{args.name}{scale}: {thesis_title(ready.protocol['thesis'])} "
          f"({ready.protocol['thesis']}), {ready.protocol['path']}\n")
    print(settings_table(ready.protocol, ready.rows) + "\n")
    cmd = experiment_command(args.name + scale.replace(" --", "-"), ready.sets)
    print(" ".join(shlex.quote(c) for c in cmd), flush=True)
    if args.dry_run:
        return
    jobs = default_jobs(variant_threads(ready.params))
    if jobs > 1:  # the stages first, J at a time, in the params dvc exp run makes; it then finds them done
        from dvc.utils.hydra import apply_overrides

        params_file = root / "params.yaml"  # the file dvc exp run edits
        original = params_file.read_bytes()
        try:
            apply_overrides(params_file, ready.sets)
            status = repro([], cwd=str(root), jobs=jobs)
        finally:  # as the user left it: dvc exp run applies the same overrides (a deletion applies only once)
            params_file.write_bytes(original)
        if status:
            sys.exit(status)
        print(f"stages done, {jobs} at a time; dvc exp run records them:", flush=True)
    sys.exit(subprocess.run(cmd, cwd=root).returncode)


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["repro"]:  # every further argument but --jobs is dvc repro's own
        from posereg.progress import main as repro

        run_stage(lambda: sys.exit(repro(argv[1:])))
    ap = argparse.ArgumentParser(prog="posereg", description="posereg command line")
    sub = ap.add_subparsers(dest="command", required=True)
    predict = sub.add_parser("predict", help="poses, in real units, of new images")
    predict.add_argument("--model", required=True, help="a models/<variant>/seed<seed>/model.pt")
    predict.add_argument("--out", help="write a CSV here instead of printing it")
    predict.add_argument("images", nargs="+")
    protocol = sub.add_parser("protocol", help="run a thesis protocol (protocols/<name>.yaml) as a DVC experiment")
    protocol.add_argument("name", help="ultrasound_posenet, spaceynet, posecap or posecap_norb (protocols/<name>.yaml)")
    protocol.add_argument("--paper", action="store_true", help="the thesis's own scale (a GPU's work)")
    protocol.add_argument("--smoke", action="store_true",
                          help="with --paper: every stage at the thesis's scale, each variant 3 optimiser steps, one seed")
    protocol.add_argument("-S", "--set", action="append", default=[], help="a further override, as dvc exp run -S")
    protocol.add_argument("--params", default="params.yaml")
    protocol.add_argument("--dry-run", action="store_true",
                          help="check, print the settings table and the dvc exp run command, run nothing")
    sub.add_parser("repro", help="dvc repro with each stage numbered (k of N) and timed, --jobs J stages at a time "
                   "(default: the cores over train.threads); dvc repro's arguments follow")
    args = ap.parse_args(argv)
    run_stage(lambda: (_protocol if args.command == "protocol" else _predict)(args))


if __name__ == "__main__":
    main()
