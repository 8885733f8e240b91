"""The capture stage: produce ``data/raw`` from a source named in ``capture.source``.

Every source is registered in :data:`SOURCES` and returns a :class:`~posereg.capture.layout.Capture`, which
:func:`~posereg.capture.layout.write_capture` writes in the raw layout of DESIGN.md.
"""

from __future__ import annotations

from pathlib import Path

from posereg.capture.layout import Capture, write_capture
from posereg.registry import Registry
from posereg.settings import CaptureSettings

# capture.source: the function that produces each source's Capture
SOURCES = Registry("source")


@SOURCES.register("synthetic_room")
def _room(cfg: CaptureSettings) -> Capture:
    from posereg.capture.room import render_room

    rm = cfg.room
    room = render_room(frames=rm.frames, width=rm.width, height=rm.height, trajectory=rm.trajectory, seed=cfg.seed,
                       fov_deg=rm.fov_deg)
    return Capture(room.images, room.centres, room.quats,
                   {"source": cfg.source, "trajectory": rm.trajectory, "units": "m", "labels": "sfm"},
                   K=room.K, depths_mm=room.depths_mm)


@SOURCES.register("synthetic_ultrasound")
def _ultrasound(cfg: CaptureSettings) -> Capture:
    from posereg.capture.ultrasound import render_ultrasound

    us = cfg.ultrasound
    return render_ultrasound(us.preset, us.frames, cfg.seed, us.noise_mm, us.passes)


@SOURCES.register("synthetic_turntable")
def _turntable(cfg: CaptureSettings) -> Capture:
    from posereg.capture.turntable import render_turntable

    tt = cfg.turntable
    return render_turntable(tt.frames, tt.width, tt.height, cfg.seed, lightings=tt.lightings, distance=tt.distance,
                            rgb=tt.rgb, fov_deg=tt.fov_deg)


@SOURCES.register("video")
@SOURCES.register("folder")
def _import(cfg: CaptureSettings) -> Capture:
    """folder or video: a data set the user already has."""
    from posereg.capture.importers import import_dataset

    folder = cfg.folder
    if not isinstance(folder.path, str) or not Path(folder.path).exists():
        raise folder.view().fail("path", folder.path, "an existing file or folder to import")
    cap = import_dataset(Path(folder.path), _import_format(cfg), units=folder.units, every=folder.every,
                         keep_split=folder.keep_split, options=folder.options)
    cap.info["path"] = folder.path  # names the capture in later stages' messages
    return cap


def check_source(cfg: CaptureSettings) -> None:
    """What can be checked of ``capture`` before anything is captured (the sources stage): the source, and
    its section's choices (the room's trajectory, the ultrasound preset, the import format and its options)."""
    source = cfg.view().choice("source", SOURCES.names())
    if source == "synthetic_room":
        from posereg.capture.room import check_trajectory

        check_trajectory(cfg.room.trajectory)
    elif source == "synthetic_ultrasound":
        from posereg.capture.ultrasound import check_preset

        check_preset(cfg.ultrasound.preset)
    elif source in ("folder", "video"):
        from posereg.capture.importers import check_options

        check_options(cfg.folder.options, _import_format(cfg))


def _import_format(cfg: CaptureSettings) -> str:
    """``capture.folder.format`` of a folder import (one of the importers' FORMATS but video), or video."""
    from posereg.capture.importers import FORMATS

    if cfg.source == "video":
        return "video"
    return cfg.folder.view().choice("format", [f for f in FORMATS if f != "video"])


def capture_source(cfg: CaptureSettings, out: Path) -> dict:
    """Capture the source configured in ``cfg`` into the folder ``out``; returns capture.json."""
    produce = SOURCES.get(cfg.view().choice("source", SOURCES.names()))
    return write_capture(out, produce(cfg), cfg.seed)
