"""sources: every setting of params.yaml checked, then per stage script the posereg files it imports (transitively)
with their md5, to data/sources/<script>.json.

Every other stage depends on its own manifest, so a code change re-runs exactly the stages that
import a changed file (posereg.sources), and a bad setting is refused here, in one line, before any other
stage writes anything (posereg.training.check_run, posereg.capture.check_source).
"""

import argparse
import json
from pathlib import Path

from posereg.capture import check_source
from posereg.settings import CaptureSettings, load_params
from posereg.sources import manifest
from posereg.stage import atomic_dir, run_stage
from posereg.training import check_run


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--root", required=True, help="the repository: stages/*.py and src/posereg")
    ap.add_argument("--params", default="params.yaml")
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    params = load_params(args.params)
    check_run(params)
    check_source(CaptureSettings.of(params))
    root = Path(args.root).resolve()
    scripts = sorted((root / "stages").glob("*.py"))
    with atomic_dir(args.out) as tmp:
        for script in scripts:
            entry = manifest(script, root)
            (tmp / f"{script.stem}.json").write_text(json.dumps(entry, indent=2, sort_keys=True) + "\n")
    print(f"sources: {len(scripts)} stage scripts -> {args.out}")


if __name__ == "__main__":
    run_stage(main)
