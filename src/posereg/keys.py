"""The keys params.yaml may hold, section by section: any other key is a typo and is refused.

Only names live here; every value and default lives in params.yaml, and the code that reads a
section validates its values (``params.Section``). ``tests/test_keys.py`` keeps these lists equal
to the keys of the shipped params.yaml and the training keys equal to ``training.TrainConfig``.
Sections whose keys the user chooses (variant names, importer options, threshold units) are in
``USER_KEYED``; a variant's own keys are checked against its architecture when it is built.
"""

from __future__ import annotations

from difflib import get_close_matches

from posereg.errors import PoseregError

TRAIN = frozenset({
    "target", "loss", "beta", "scaled_range_floor", "optimizer", "lr", "weight_decay", "lr_schedule", "lr_decay",
    "decay_steps", "step_epochs",
    "lr_steps", "warmup_steps", "epochs", "batch_size", "image_size", "random_crop", "validation_fraction", "patience",
    "depth_weight", "depth_max_mm", "device", "precision", "threads", "cudnn_benchmark", "resume_every_s",
})

SECTIONS: dict[str, frozenset] = {
    "": frozenset({"seeds", "loss", "capture", "crop", "image", "sfm", "standardize", "split", "train", "models", "combine",
                   "localize", "retrieve", "evaluate", "report"}),
    "capture": frozenset({"source", "seed", "trajectory", "frames", "width", "height", "fov_deg", "preset",
                          "ultrasound", "turntable", "path", "format", "units", "every", "keep_split", "options"}),
    "capture.ultrasound": frozenset({"frames", "noise_mm"}),
    "capture.turntable": frozenset({"frames", "width", "height", "lightings", "distance", "rgb"}),
    "crop": frozenset({"mode", "box"}),
    "image": frozenset({"resize", "size"}),
    "sfm": frozenset({"labels", "matching", "overlap", "max_num_features", "min_registered_fraction",
                      "align_to_ground_truth", "seed"}),
    "standardize": frozenset({"method", "min_relative_spread", "min_spread_over_noise"}),
    "split": frozenset({"strategy", "train_fraction", "block_size", "seed"}),
    "train": TRAIN - {"loss"},  # the loss is top-level or a variant's own
    "localize": frozenset({"min_tri_angle_deg", "max_reprojection_error_px", "ratio", "max_error_px", "min_inliers",
                           "seed"}),
    "retrieve": frozenset({"descriptor", "k", "weighting", "vocabulary_size", "dense_step", "max_features", "seed"}),
    "evaluate": frozenset({"thresholds", "relative", "angle_error"}),
    "report": frozenset({"baselines", "chance_factor", "chance_min_rotation_deg", "chance_min_position", "claims",
                         "claim_margin", "alpha", "visualize", "visualize_steps", "protocol"}),
}
USER_KEYED = frozenset({"models", "combine", "capture.options", "evaluate.thresholds"})


def unknown_key(where: str, name: str, key: str, known) -> PoseregError:
    """'<where>: unknown key '<name>'; did you mean '<nearest>'?' (or the keys allowed, when none is near)."""
    full = f"{name}.{key}" if name else key
    near = get_close_matches(str(key), sorted(known), n=1, cutoff=0.6)
    if near:
        hint = f"did you mean '{f'{name}.{near[0]}' if name else near[0]}'?"
    else:
        hint = f"expected one of {sorted(known)}" if known else "this section takes no keys"
    return PoseregError(f"{where}: unknown key '{full}'; {hint}")


def check_keys(params: dict, where: str = "params.yaml") -> None:
    """Refuse the first key of ``params`` that no section lists, naming its full dotted path."""
    _check(params, "", where)


def _check(node: dict, name: str, where: str) -> None:
    known = SECTIONS[name]
    for key, value in node.items():
        if key not in known:
            raise unknown_key(where, name, key, known)
        child = f"{name}.{key}" if name else str(key)
        if child in SECTIONS and isinstance(value, dict):
            _check(value, child, where)
