"""Issue 14 catalogue: the shipped models and the committed decks are package data.

They live under ``src/mldem/models`` and ``src/mldem/examples`` (the checkout's ``models``
and ``examples`` are symlinks to them), are read with ``importlib.resources``, and
pyproject's package-data globs carry every one of them into a wheel
(``test_install.py`` installs one)."""

from __future__ import annotations

import importlib.resources
import json
import tomllib
from pathlib import Path

from mldem.experiments import common
from mldem.ml.inference import _shipped_dirs, resolve_model_path

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = [
    "ellipse-0.5",
    "ellipse-0.5-gap",
    "ellipse-0.5-paper",
    "grain-1",
    "grain-1-gap",
    "grain-1-paper",
]
PACKAGE_DATA = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"][
    "package-data"
]["mldem"]


def _covered(relative: str) -> bool:
    """Whether a package-data glob of pyproject.toml matches ``relative`` (under mldem/)."""
    return any(
        Path(relative).match(glob) and glob.count("/") == relative.count("/")
        for glob in PACKAGE_DATA
    )


def test_package_holds_the_shipped_models():
    models = importlib.resources.files("mldem") / "models"
    names = sorted(p.name for p in models.iterdir() if p.is_dir())
    assert names == SHIPPED
    for name in SHIPPED:
        manifest = json.loads((models / name / "manifest.json").read_text())
        assert isinstance(manifest, dict) and manifest
        assert (models / name / "weights.npz").is_file()
        assert _covered(f"models/{name}/manifest.json")
        assert _covered(f"models/{name}/weights.npz")
        assert resolve_model_path(name) == Path(str(models / name))
    assert (models / "README.md").is_file() and _covered("models/README.md")
    assert Path(str(models)) in _shipped_dirs()


def test_package_holds_every_committed_deck():
    examples = importlib.resources.files("mldem") / "examples"
    decks = sorted(p.name for p in examples.iterdir() if p.name.endswith(".toml"))
    assert len(decks) >= 10
    for name in decks:
        assert _covered(f"examples/{name}")
        assert common.deck_path(name.removesuffix(".toml")) == Path(str(examples / name))
        raw = tomllib.loads((examples / name).read_text())
        for block in raw.get("particles", []):
            if block.get("generator") == "packing_state":  # its state ships beside it
                assert (Path(str(examples)) / block["file"]).is_file(), (name, block["file"])
                assert _covered(f"examples/{block['file']}")
    states = sorted(p.name for p in (examples / "data").iterdir())
    assert states and all(_covered(f"examples/data/{s}") for s in states)


def test_checkout_paths_are_symlinks_to_the_package_data():
    for name in ("models", "examples"):
        link = ROOT / name
        assert link.is_symlink(), f"{name} should be a symlink to src/mldem/{name}"
        assert link.resolve() == (ROOT / "src" / "mldem" / name).resolve()
    assert (ROOT / "examples" / "data" / "packing_state_geo.npz").is_file()
    assert (ROOT / "models" / "README.md").is_file()
