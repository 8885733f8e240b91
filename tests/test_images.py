"""Crop and resize keep the pinhole model: a 3-D point projects to the transformed pixel."""

import numpy as np
import pandas as pd
import pytest

from posereg import io
from posereg.errors import PoseregError
from posereg.geometry import look_at_rotation, project, rotmat_to_quat
from posereg.images import crop_resize_folder, plan_crop_resize
from posereg.settings import Crop, Image

CAM = {"model": "PINHOLE", "width": 320, "height": 240, "fx": 200.0, "fy": 210.0, "cx": 161.0, "cy": 118.0}


def settings(crop: dict, image: dict) -> tuple[Crop, Image]:
    """The crop and image sections of ``crop`` and ``image``, box and size unset where the mode takes none."""
    return Crop(**{"box": None, **crop}), Image(**{"size": 120, **image})


def plan(width, height, crop, image):
    return plan_crop_resize(width, height, *settings(crop, image))


@pytest.mark.parametrize(
    "crop,image,size",
    [
        ({"mode": "none"}, {"resize": "none"}, (320, 240)),
        ({"mode": "none"}, {"resize": "shorter", "size": 120}, (160, 120)),
        ({"mode": "center_square"}, {"resize": "square", "size": 96}, (96, 96)),
        ({"mode": "box", "box": [10, 20, 200, 150]}, {"resize": "shorter", "size": 75}, (100, 75)),
    ],
)
def test_point_projects_to_the_transformed_pixel(crop, image, size):
    p = plan(320, 240, crop, image)
    assert (p.out_w, p.out_h) == size
    new = p.camera(CAM)
    centre = np.array([0.1, -0.2, 0.3])
    q = rotmat_to_quat(look_at_rotation([1.0, 0.2, -0.1]))
    points = centre + np.array([[3.0, 0.1, 0.05], [3.0, -0.3, 0.2], [2.5, 0.25, -0.2]])
    uv_src = project(io.camera_matrix(CAM), centre, q, points)
    uv_new = project(io.camera_matrix(new), centre, q, points)
    # Continuous pixel coordinates: crop shifts, resize scales.
    expected = (uv_src - [p.x, p.y]) * [p.out_w / p.w, p.out_h / p.h]
    np.testing.assert_allclose(uv_new, expected, atol=1e-9)


def test_resized_image_content_lands_at_the_transformed_pixel():
    # A bright 8x8 block centred at continuous (x, y) = (100, 60) in a 320x240 image.
    img = np.zeros((240, 320), np.uint8)
    img[56:64, 96:104] = 255
    p = plan(320, 240, {"mode": "box", "box": [40, 20, 200, 160]}, {"resize": "square", "size": 100})
    out = p.apply(img).astype(float)
    ys, xs = np.mgrid[: out.shape[0], : out.shape[1]]
    cx = (out * (xs + 0.5)).sum() / out.sum()
    cy = (out * (ys + 0.5)).sum() / out.sum()
    assert cx == pytest.approx((100 - 40) * 100 / 200, abs=0.05)
    assert cy == pytest.approx((60 - 20) * 100 / 160, abs=0.05)


def test_crop_box_outside_the_image_is_refused():
    with pytest.raises(PoseregError, match=r"crop.box: expected a box inside the 320x240 image"):
        plan(320, 240, {"mode": "box", "box": [200, 0, 200, 100]}, {"resize": "none"})


def test_folder_with_depth_and_mixed_sizes(tmp_path):
    raw = tmp_path / "raw"
    (raw / "frames").mkdir(parents=True)
    (raw / "depth").mkdir()
    names = ["a.png", "b.png"]
    for n in names:
        io.write_image(np.full((48, 64, 3), 100, np.uint8), raw / "frames" / n)
        io.write_depth(np.full((48, 64), 1500.0), raw / "depth" / n)
    io.write_table(pd.DataFrame({"image": names, "sequence": 0, "t": [0, 1]}), raw / "capture.csv")
    io.write_json(dict(CAM, width=64, height=48, cx=32.0, cy=24.0), raw / "camera.json")
    out = tmp_path / "out"
    crop_resize_folder(raw, out, *settings({"mode": "none"}, {"resize": "shorter", "size": 24}))
    assert io.read_image(out / "frames" / "a.png").shape == (24, 32, 3)
    np.testing.assert_array_equal(io.read_depth(out / "depth" / "b.png"), 1500.0)
    assert io.read_camera(out / "camera.json")["fx"] == pytest.approx(100.0)
    io.write_image(np.zeros((40, 64, 3), np.uint8), raw / "frames" / "b.png")
    with pytest.raises(PoseregError, match=r"b.png: image is 64x40, but a.png is 64x48"):
        crop_resize_folder(raw, tmp_path / "out2", *settings({"mode": "none"}, {"resize": "none"}))


def test_auto_crop_takes_the_capture_region_or_nothing():
    boxed = plan_crop_resize(850, 649, *settings({"mode": "auto"}, {"resize": "none"}), [150, 62, 555, 555])
    assert (boxed.x, boxed.y, boxed.w, boxed.h) == (150, 62, 555, 555)
    whole = plan(320, 240, {"mode": "auto"}, {"resize": "none"})
    assert (whole.x, whole.y, whole.w, whole.h) == (0, 0, 320, 240)
