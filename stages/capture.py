"""capture: render or import the raw capture into data/raw (DESIGN.md, Data contracts)."""

import argparse

from posereg import io
from posereg.capture import capture_source
from posereg.settings import CaptureSettings, load_params
from posereg.sources import MANIFEST, folder_manifest
from posereg.stage import atomic_dir, run_stage


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--params", default="params.yaml")
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    settings = CaptureSettings.of(load_params(args.params))
    with atomic_dir(args.out) as tmp:
        info = capture_source(settings, tmp)
        io.write_json(folder_manifest(tmp), tmp / MANIFEST)  # what DVC tracks in place of the folder
    print(f"capture: {info['frames']} frames of {info['width']}x{info['height']} from {info['source']}")


if __name__ == "__main__":
    run_stage(main)
