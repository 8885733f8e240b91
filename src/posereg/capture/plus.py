"""PLUS toolkit tracked ultrasound sequences (``.igs.mha`` / ``.seq.mha``, MetaImage).

A MetaImage file is a text header of ``Key = value`` lines ending with ``ElementDataFile``,
then the pixels: ``DimSize = width height frames`` 8-bit samples, x fastest, raw or zlib
(``CompressedData = True``), in the same file (``LOCAL``) or in the file the header names.
PLUS adds per-frame fields ``Seq_FrameNNNN_<Name>Transform`` (4x4 row-major, millimetres),
``…TransformStatus`` (``OK``, or ``INVALID``/``MISSING``/``OUT_OF_VIEW``…), ``…_Timestamp``
(seconds) and ``…_ImageStatus``. See PlusLib's ``vtkPlusMetaImageSequenceIO``.
"""

from __future__ import annotations

import re
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from posereg import io
from posereg.errors import PoseregError

_MAX_HEADER_LINES = 2_000_000  # a header line per frame field; stops runaway reads of non-MetaImage files
_FRAME_FIELD = re.compile(r"Seq_Frame(\d+)_(\w+)$")


@dataclass
class PlusSequence:
    """The frames of one sequence file and its per-frame fields."""

    path: Path
    header: dict[str, str]  # the global (non ``Seq_Frame``) header fields
    images: np.ndarray  # (N, H, W) uint8
    fields: list[dict[str, str]]  # per frame: field name without ``Seq_FrameNNNN_`` -> value
    frame_ids: list[int]  # the NNNN of each frame, in file order

    def transform_names(self) -> list[str]:
        """Names ``X`` of the ``XTransform`` fields any frame has, e.g. ``ProbeToTracker``."""
        names = {k[: -len("Transform")] for f in self.fields for k in f if k.endswith("Transform")}
        return sorted(names)

    def transform(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """``(matrices (N, 4, 4), valid (N,))`` of the ``<name>Transform`` field of every frame.

        A frame is valid when the field is there and its ``…TransformStatus`` is ``OK`` (or
        absent, as in files older than the status fields). Invalid frames get NaN matrices.
        """
        key = f"{name}Transform"
        if not any(key in f for f in self.fields):
            raise PoseregError(
                f"{self.path}: no frame has a {key!r} field; transforms in this file: "
                f"{', '.join(self.transform_names()) or 'none'} (set options probe_transform / reference_transform)"
            )
        mats = np.full((len(self.fields), 4, 4), np.nan)
        valid = np.zeros(len(self.fields), dtype=bool)
        for i, f in enumerate(self.fields):
            if key not in f or f.get(key + "Status", "OK").strip().upper() != "OK":
                continue
            field_name = f"Seq_Frame{self.frame_ids[i]:04d}_{key}"
            try:
                values = np.array(f[key].split(), dtype=np.float64)
            except ValueError:
                raise PoseregError(f"{self.path}: {field_name}: expected 16 numbers, got {f[key]!r}") from None
            if values.size != 16 or not np.isfinite(values).all():
                raise PoseregError(f"{self.path}: {field_name}: expected 16 finite numbers, got {f[key]!r}")
            mats[i] = values.reshape(4, 4)
            valid[i] = True
        return mats, valid

    def timestamps(self) -> np.ndarray:
        """Seconds per frame (NaN where a frame has no ``Timestamp``)."""
        out = np.full(len(self.fields), np.nan)
        for i, f in enumerate(self.fields):
            try:
                out[i] = float(f["Timestamp"])
            except (KeyError, ValueError):
                pass
        return out

    def image_ok(self) -> np.ndarray:
        return np.array([f.get("ImageStatus", "OK").strip().upper() == "OK" for f in self.fields])


def read_plus_sequence(path: str | Path) -> PlusSequence:
    """Read one MetaImage sequence file, refusing anything but 8-bit single-channel frames."""
    path = Path(path)
    if not path.is_file():
        raise PoseregError(f"{path}: file not found")
    header: dict[str, str] = {}
    frames: dict[int, dict[str, str]] = {}
    with open(path, "rb") as f:
        for _ in range(_MAX_HEADER_LINES):
            raw = f.readline()
            if not raw:
                raise PoseregError(f"{path}: header ends without an ElementDataFile line; not a MetaImage file")
            try:
                line = raw.decode("ascii").strip()
            except UnicodeDecodeError:
                raise PoseregError(
                    f"{path}: binary data before the ElementDataFile line; not a MetaImage file") from None
            if not line:
                continue
            key, sep, value = line.partition("=")
            if not sep:
                raise PoseregError(f"{path}: header line {line[:60]!r} is not 'Key = value'; not a MetaImage file")
            key, value = key.strip(), value.strip()
            m = _FRAME_FIELD.match(key)
            if m:
                frames.setdefault(int(m.group(1)), {})[m.group(2)] = value
            else:
                header[key] = value
            if key == "ElementDataFile":
                break
        else:
            raise PoseregError(f"{path}: header longer than {_MAX_HEADER_LINES} lines")
        data_file = header["ElementDataFile"]
        if data_file == "LOCAL":
            payload = f.read()
        elif data_file.upper().startswith("LIST"):
            raise PoseregError(f"{path}: ElementDataFile = LIST (one file per slice) is not supported")
        else:
            payload = None
    if payload is None:  # a .mhd header naming its .raw / .zraw beside it
        pixels = io.resolve_inside(path.parent, data_file)
        if not pixels.is_file():
            raise PoseregError(f"{path}: ElementDataFile {data_file!r} not found beside the header")
        payload = pixels.read_bytes()
    images = _decode_pixels(path, header, payload)
    ids = sorted(frames)
    if len(images) != len(ids):
        raise PoseregError(f"{path}: DimSize has {len(images)} frames but the header describes {len(ids)}")
    return PlusSequence(path, header, images, [frames[i] for i in ids], ids)


def _decode_pixels(path: Path, header: dict[str, str], payload: bytes) -> np.ndarray:
    if header.get("ElementType", "MET_UCHAR") != "MET_UCHAR":
        raise PoseregError(f"{path}: ElementType {header['ElementType']}; expected MET_UCHAR (8-bit frames)")
    if int(header.get("ElementNumberOfChannels", "1")) != 1:
        raise PoseregError(f"{path}: ElementNumberOfChannels {header['ElementNumberOfChannels']}; expected 1")
    try:
        dims = [int(v) for v in header["DimSize"].split()]
    except (KeyError, ValueError):
        raise PoseregError(f"{path}: missing or bad DimSize; expected 'width height frames'") from None
    if len(dims) == 2:
        dims.append(1)
    if len(dims) != 3 or min(dims) < 1:
        raise PoseregError(f"{path}: DimSize {header['DimSize']!r}; expected 'width height frames'")
    width, height, n = dims
    expected = width * height * n
    if header.get("CompressedData", "False").strip().lower() == "true":
        declared = header.get("CompressedDataSize")
        if declared is not None and declared.strip() != str(len(payload)):
            raise PoseregError(f"{path}: CompressedDataSize = {declared.strip()} but the file holds {len(payload)} "
                               "bytes of compressed data; expected them to agree (a truncated or edited file)")
        try:
            payload = zlib.decompress(payload)
        except zlib.error as exc:
            raise PoseregError(f"{path}: CompressedData = True but the data is not zlib ({exc})") from None
    if len(payload) != expected:
        raise PoseregError(
            f"{path}: pixel data has {len(payload)} bytes; DimSize {width}x{height}x{n} needs {expected}")
    return np.frombuffer(payload, dtype=np.uint8).reshape(n, height, width)
