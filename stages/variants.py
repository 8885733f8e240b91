"""variants: every variant's resolved settings (arch, options, training config) to data/variants/<variant>.json.

Each train@<variant>-<seed> depends on its own file, not on the params it came from, so a change
of the top-level loss re-trains only the variants that use it, and every setting is checked
before any training starts.
"""

import argparse

from posereg import io
from posereg.settings import load_params
from posereg.stage import atomic_dir, run_stage
from posereg.training import check_run
from posereg.variants import variant_settings


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--params", default="params.yaml")
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    settings = {name: variant_settings(*resolved) for name, resolved in check_run(load_params(args.params)).items()}
    with atomic_dir(args.out) as tmp:
        for name, entry in settings.items():
            io.write_json(entry, tmp / f"{name}.json")
    print(f"variants: {len(settings)} resolved -> {args.out}")


if __name__ == "__main__":
    run_stage(main)
