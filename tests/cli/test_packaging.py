"""A wheel carries the shipped scenes: `pip install .` (not editable) can run `shadelab render`.

pyproject.toml maps scenes/ to the package shadelab.scene_files and lists the file kinds it
ships; every file of scenes/ must match one, or the installed copy lacks it (a test cannot
build the wheel here: that needs setuptools >= 68 from the package registry).
"""
import os
import tomllib

from checks import REPOSITORY
from shadelab import scenes


def _setuptools():
    with open(os.path.join(REPOSITORY, "pyproject.toml"), "rb") as f:
        return tomllib.load(f)["tool"]["setuptools"]


def test_every_file_of_scenes_is_package_data():
    from pathlib import Path
    config = _setuptools()
    assert config["package-dir"]["shadelab.scene_files"] == "scenes"
    assert "shadelab.scene_files" in config["packages"]
    folder = Path(REPOSITORY) / "scenes"
    shipped = {p for pattern in config["package-data"]["shadelab.scene_files"] for p in folder.glob(pattern)}
    files = {p for p in folder.rglob("*") if p.is_file() and "__pycache__" not in p.parts}
    assert len(files) > 20 and files <= shipped, sorted(str(p.relative_to(folder)) for p in files - shipped)


def test_a_source_tree_reads_its_own_scenes_folder():
    assert scenes.SCENES_DIR == os.path.join(REPOSITORY, "scenes")
    assert {"default", "lights_ibl"} <= {info.name for info in scenes.list_scenes()}
