"""Every stage depends on the manifest of the code it imports (data/sources) and on the frames manifest."""

from __future__ import annotations

import hashlib
import re
import shutil
from pathlib import Path

import yaml

from posereg.sources import MANIFEST, folder_manifest, imported_files, manifest

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"


def _stages():
    spec = yaml.safe_load((ROOT / "dvc.yaml").read_text())
    for name, stage in spec["stages"].items():
        yield name, stage["cmd"], stage.get("deps", [])


def test_every_stage_depends_on_its_own_code_manifest_and_no_code_file():
    checked = 0
    for name, cmd, deps in _stages():
        script = re.search(r"stages/(\w+)\.py", cmd)
        assert script, f"stage {name}: command {cmd!r} runs no stages/*.py script"
        if name == "sources":
            assert sorted(deps) == ["src/posereg", "stages"], deps
            continue
        assert f"data/sources/{script.group(1)}.json" in deps, f"stage {name}: no dep on its code manifest"
        code = [d for d in deps if d.startswith(("src/", "stages/"))]
        assert not code, f"stage {name}: code deps {code} beside its manifest"
        checked += 1
    assert checked >= 10


def test_stages_reading_frames_depend_on_the_frames_manifest():
    readers = {"data/frames": 0, "data/sfm_frames": 0}
    for name, cmd, deps in _stages():
        for folder in readers:
            assert folder not in deps and f"{folder}/frames" not in deps, f"stage {name}"
            if f"--frames {folder} " in cmd or (folder == "data/frames" and "/train.py" in cmd):
                assert f"{folder}/{MANIFEST}" in deps, f"stage {name} reads {folder} without the manifest dep"
                readers[folder] += 1
    assert readers["data/frames"] >= 4 and readers["data/sfm_frames"] == 2  # sfm and localize


def test_no_stage_walks_the_raw_capture_folder():
    """capture writes data/raw/manifest.json; crop_resize, its one reader, depends on that file."""
    stages = {name: deps for name, _, deps in _stages()}
    assert all("data/raw" not in deps for deps in stages.values())
    assert f"data/raw/{MANIFEST}" in stages["crop_resize"]


def test_the_import_scan_sees_transitive_imports():
    files = imported_files(ROOT / "stages" / "evaluate.py", SRC)
    rel = {f.relative_to(SRC).as_posix() for f in files}
    assert {"posereg/inference.py", "posereg/geometry.py", "posereg/errors.py", "posereg/__init__.py"} <= rel
    # the capture package's registry imports every module of the package
    capture = {f.relative_to(SRC).as_posix() for f in imported_files(ROOT / "stages" / "capture.py", SRC)}
    assert {p.relative_to(SRC).as_posix() for p in (SRC / "posereg" / "capture").glob("*.py")} <= capture
    assert "posereg/inference.py" not in capture
    report = {p.relative_to(SRC).as_posix() for p in imported_files(ROOT / "stages" / "report.py", SRC)}
    assert {"posereg/claims.yaml", "posereg/published.yaml"} <= report  # a module's own data file is its code


def test_a_code_edit_changes_exactly_the_manifests_of_scripts_importing_it(tmp_path):
    for part in ("stages", "src/posereg"):
        shutil.copytree(ROOT / part, tmp_path / part, ignore=shutil.ignore_patterns("__pycache__"))
    scripts = sorted((tmp_path / "stages").glob("*.py"))
    before = {s.stem: manifest(s, tmp_path) for s in scripts}
    assert before["evaluate"]["files"]["stages/evaluate.py"] == hashlib.md5(
        (ROOT / "stages" / "evaluate.py").read_bytes()).hexdigest()
    with open(tmp_path / "src/posereg/inference.py", "a") as f:
        f.write("\n# an edit\n")
    after = {s.stem: manifest(s, tmp_path) for s in scripts}
    changed = {k for k in before if before[k] != after[k]}
    importing = {k for k, m in before.items() if "src/posereg/inference.py" in m["files"]}
    assert changed == importing and "evaluate" in changed and "capture" not in changed


def test_the_folder_manifest_lists_every_file_but_itself(tmp_path):
    (tmp_path / "frames").mkdir()
    (tmp_path / "frames" / "a.png").write_bytes(b"abc")
    (tmp_path / "frames.csv").write_text("image\na.png\n")
    (tmp_path / MANIFEST).write_text("{}")
    got = folder_manifest(tmp_path)
    assert got == {"frames.csv": hashlib.md5(b"image\na.png\n").hexdigest(),
                   "frames/a.png": "900150983cd24fb0d6963f7d28e17f72"}  # md5("abc"), RFC 1321's test suite


def test_no_unsafe_loading_or_shell():
    """No torch.load without weights_only=True, no pickle, no shell=True anywhere in the code."""
    for path in [*(ROOT / "src").rglob("*.py"), *(ROOT / "stages").glob("*.py")]:
        text = path.read_text()
        for match in re.finditer(r"torch\.load\(([^)]*)\)", text):
            assert "weights_only=True" in match.group(1), f"{path}: {match.group(0)}"
        assert "shell=True" not in text and "import pickle" not in text, path
