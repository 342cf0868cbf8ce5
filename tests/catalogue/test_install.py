"""Issue 14 catalogue: a non-editable install works away from the checkout.

Builds a wheel of the working tree (``pip wheel --no-deps``), installs it into a
temporary folder (``pip install --no-deps --target``) and, from another temporary
folder with ``PYTHONPATH`` naming only that install (and a stand-in ``torch`` that
refuses to import, since neither inference nor the experiments may need it):
loads a shipped model, runs an experiment on a committed deck with both resolvers,
and ``mldem run`` on a committed deck read from the installed package data (its
packing state found beside the deck). The installed copy compiles its numba kernels
afresh (a new source path): that is most of the runtime.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

pytestmark = pytest.mark.slow

CHECK = textwrap.dedent(
    """
    import json, sys
    from pathlib import Path

    import mldem
    from mldem.ml.inference import NetworkResolver

    site = Path(sys.argv[1]).resolve()
    assert Path(mldem.__file__).resolve().is_relative_to(site), mldem.__file__
    net = NetworkResolver.load("ellipse-0.5")
    c = net.particle_particle(1.0, (0.0, 0.0, 0.3), 1.6, (1.05, 0.62, 2.0))
    assert c is not None and c.overlap > 0
    assert "torch" not in sys.modules or sys.modules["torch"] is None
    print(json.dumps({"mldem": mldem.__file__, "overlap": c.overlap}))
    """
)

BLOCK_TORCH = 'raise ImportError("torch is blocked: an install without the train extra")\n'


def _build_wheel(tmp: Path) -> Path:
    """A wheel of a copy of the working tree (the checkout itself is left untouched)."""
    src = tmp / "src_copy"
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info")
    shutil.copytree(ROOT / "src", src / "src", ignore=ignore)
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, src / name)
    cmd = [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(tmp / "wheel")]
    try:  # the venv's own setuptools when it is recent enough: no index needed
        import setuptools

        if int(setuptools.__version__.split(".")[0]) >= 68:
            cmd.append("--no-build-isolation")
    except ImportError:
        pass
    subprocess.run([*cmd, str(src)], check=True, capture_output=True, text=True)
    (wheel,) = (tmp / "wheel").glob("mldem-*.whl")
    return wheel


def _run(args: list[str], cwd: Path, env: dict[str, str]) -> subprocess.CompletedProcess:
    proc = subprocess.run(args, cwd=cwd, env=env, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, f"{args}\nstdout:\n{proc.stdout}\nstderr:\n{proc.stderr}"
    return proc


def test_installed_wheel_runs_away_from_the_checkout(tmp_path):
    wheel = _build_wheel(tmp_path)
    site = tmp_path / "site"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(site), wheel],
        check=True,
        capture_output=True,
        text=True,
    )
    assert (site / "mldem" / "models" / "ellipse-0.5" / "weights.npz").is_file()
    deck = site / "mldem" / "examples" / "irregular_compression.toml"
    assert deck.is_file() and (site / "mldem" / "examples" / "data").is_dir()

    block = tmp_path / "block"
    (block / "torch").mkdir(parents=True)
    (block / "torch" / "__init__.py").write_text(BLOCK_TORCH)
    work = tmp_path / "elsewhere"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "MLDEM_MODELS")}
    env["PYTHONPATH"] = os.pathsep.join([str(block), str(site)])
    mldem = [sys.executable, "-c", "from mldem.cli import main; main()"]

    out = json.loads(_run([sys.executable, "-c", CHECK, str(site)], work, env).stdout)
    assert Path(out["mldem"]).resolve().is_relative_to(site.resolve())

    _run(
        [*mldem, "experiment", "pendulum", "--quick", "--resolver", "both", "--out", "pend"],
        work,
        env,
    )
    summary = json.loads((work / "pend" / "summary.json").read_text())
    for case in ("case_a", "case_b"):
        assert sorted(summary[case]["runs"]) == ["GeoDEM", "NetDEM"], summary[case]["runs"]
        assert Path(summary[case]["deck"]).resolve().is_relative_to(site.resolve())
    assert (work / "pend" / "pendulum_a.png").stat().st_size > 10_000

    _run(
        [*mldem, "run", str(deck), "--out", "ic", "--duration", "0.002", "--no-progress"], work, env
    )
    run = json.loads((work / "ic" / "summary.json").read_text())
    assert run["particles"] > 100 and run["steps"] == 20
    assert (work / "ic" / "record.h5").is_file()
