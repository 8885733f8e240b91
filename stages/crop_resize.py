"""crop_resize: crop and resize frames and depth maps, carrying the intrinsics along.

The md5 of every file written goes to manifest.json, the one file later stages depend on (posereg.sources).
"""

import argparse
from pathlib import Path

from posereg import io
from posereg.images import crop_resize_folder
from posereg.settings import Crop, Image, load_params
from posereg.sources import MANIFEST, folder_manifest
from posereg.stage import atomic_dir, run_stage


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--params", default="params.yaml")
    ap.add_argument("--raw", required=True)
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    params = load_params(args.params)
    with atomic_dir(args.out) as tmp:
        info = crop_resize_folder(Path(args.raw), tmp, Crop.of(params), Image.of(params))
        io.write_json(folder_manifest(tmp), tmp / MANIFEST)
    print(f"crop_resize: crop box {info['crop_box']} -> {info['size'][0]}x{info['size'][1]}")


if __name__ == "__main__":
    run_stage(main)
