"""crop_resize: crop and resize frames and depth maps, carrying the intrinsics along: the networks' input
(image.size) in --out, and the same crops at their own resolution up to sfm.max_image_size in --sfm-out
for SfM and localisation, so that the labels do not depend on the networks' input size.

The md5 of every file written goes to each folder's manifest.json, the one file later stages depend on
(posereg.sources): a change of image.size rewrites --sfm-out byte for byte, and SfM does not re-run.
"""

import argparse
from pathlib import Path

from posereg import io
from posereg.images import crop_resize_folder
from posereg.settings import Crop, Image, load_params, Sfm
from posereg.sources import MANIFEST, folder_manifest
from posereg.stage import atomic_dir, run_stage


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--params", default="params.yaml")
    ap.add_argument("--raw", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--sfm-out", required=True)
    args = ap.parse_args()
    params = load_params(args.params)
    with atomic_dir(args.out) as tmp, atomic_dir(args.sfm_out) as sfm_tmp:
        info = crop_resize_folder(Path(args.raw), tmp, Crop.of(params), Image.of(params),
                                  sfm_out=sfm_tmp, sfm_max_size=Sfm.of(params).max_image_size)
        for folder in (tmp, sfm_tmp):
            io.write_json(folder_manifest(folder), folder / MANIFEST)
    print(f"crop_resize: crop box {info['crop_box']} -> {info['size'][0]}x{info['size'][1]} for the networks, "
          f"{info['sfm_size'][0]}x{info['sfm_size'][1]} for SfM")


if __name__ == "__main__":
    run_stage(main)
