"""What every stage script shares: one clear line for user mistakes, and atomic outputs."""

from __future__ import annotations

import contextlib
import logging
import os
import shutil
import sys
import tempfile
from pathlib import Path
from typing import Callable, Iterator

from posereg.errors import PoseregError

log = logging.getLogger("posereg")


def run_stage(main: Callable[[], None]) -> None:
    """Run a stage's ``main``; a :class:`PoseregError` becomes one line on stderr and exit 2."""
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    try:
        main()
    except PoseregError as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)


@contextlib.contextmanager
def _output_at(path: Path) -> Iterator[None]:
    """An output that cannot be created (a read-only folder, a file where a folder should be) as one line."""
    try:
        yield
    except OSError as exc:
        where = exc.filename or path
        raise PoseregError(f"{path}: cannot write this output ({exc.strerror} at {where}); expected a writable "
                           "folder on the way to it") from None


@contextlib.contextmanager
def atomic_dir(path: str | Path) -> Iterator[Path]:
    """Yield a temporary folder beside ``path`` that replaces ``path`` only when the block succeeds."""
    path = Path(path)
    with _output_at(path):
        path.parent.mkdir(parents=True, exist_ok=True)
        for stale in path.parent.glob(f".{path.name}.*"):  # left by a run that was killed
            shutil.rmtree(stale, ignore_errors=True) if stale.is_dir() else stale.unlink(missing_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.", dir=path.parent))
    try:
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    if path.exists():
        shutil.rmtree(path) if path.is_dir() and not path.is_symlink() else path.unlink()
    os.replace(tmp, path)


@contextlib.contextmanager
def atomic_file(path: str | Path) -> Iterator[Path]:
    """Yield a temporary file path beside ``path``; renamed onto ``path`` when the block succeeds."""
    path = Path(path)
    with _output_at(path):
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, name = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    os.replace(tmp, path)
