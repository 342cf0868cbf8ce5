"""mldem sweep: 8 short runs one after another against the same 8 on ``--workers 2``.

The runs: :data:`DECK` (120 ellipses, aspect 0.5, sizes 0.04-0.06 m, dropped from a
grid into a 0.6 m wide box; kn = kt = 1e6 N/m, local damping 0.7; 4 s = 40,000 steps,
about 5 s of loop each on this machine) with ``--set contact.friction=0.1,0.2,0.3,0.4
--seeds 1,2``; each run is an ``mldem run`` child process on one numba thread
(``mldem sweep`` with neither option runs them one by one in this order;
``--workers 2`` starts a LocalCluster of two one-thread worker processes). The wall
clock of the whole command (its Python start, the cluster's start and the children's
starts included) is timed: serial, ``--workers 2``, serial, ``--workers 2`` (a
shared machine: the speed-up of the means and of the fastest of each, the runs least
disturbed by other jobs; the 1-minute load average is recorded around each). The four
results.csv must agree (timing columns aside). Writes benchmarks/results/sweep.json.

    python benchmarks/sweep.py            # the 8 runs
    python benchmarks/sweep.py --quick    # 0.5 s runs (checks the harness)
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DECK = """
[run]
dt = 1e-4
duration = 4.0
record_every = 0.05
seed = 1

[contact]
kn = 1e6
kt = 1e6
friction = 0.3

[damping]
type = "local"
alpha = 0.7

[shapes.ell]
type = "ellipse"
aspect = 0.5

[[particles]]
shape = "ell"
generator = "grid"
box = [0.0, 0.0, 0.6, 1.8]
count = 120
size = [0.04, 0.06]
angle = [0.0, 3.14159]

[[walls]]
type = "segment"
p0 = [0.0, 0.0]
p1 = [0.6, 0.0]

[[walls]]
type = "segment"
p0 = [0.0, 0.0]
p1 = [0.0, 2.0]

[[walls]]
type = "segment"
p0 = [0.6, 0.0]
p1 = [0.6, 2.0]
"""
SETS = ["--set", "contact.friction=0.1,0.2,0.3,0.4", "--seeds", "1,2"]
MLDEM = [sys.executable, "-c", "from mldem.cli import main; main()"]
TIMES = ("wall_s", "run_wall_s")


def rows(folder: Path) -> list[dict]:
    with (folder / "results.csv").open() as fh:
        return [{k: v for k, v in r.items() if k not in TIMES} for r in csv.DictReader(fh)]


def timed(args: list[str]) -> dict:
    load0 = os.getloadavg()[0]
    start = time.perf_counter()
    proc = subprocess.run([*MLDEM, "sweep", *args, "--no-progress"], capture_output=True, text=True)
    wall = time.perf_counter() - start
    if proc.returncode != 0:
        raise SystemExit(f"mldem sweep failed:\n{proc.stdout}\n{proc.stderr}")
    return {"wall_s": round(wall, 2), "load_before": load0, "load_after": os.getloadavg()[0]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="0.5 s runs")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "sweep.json"))
    a = ap.parse_args()
    duration = ["--set", "run.duration=0.5"] if a.quick else []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        deck = tmp / "settle.toml"
        deck.write_text(DECK)
        # warm numba's cache (the first run of a fresh cache compiles for ~20 s)
        subprocess.run([*MLDEM, "run", str(deck), "--out", str(tmp / "warm"), "--no-progress",
                        "--duration", "0.01"], check=True, capture_output=True)  # fmt: skip
        base = [str(deck), *SETS, *duration]
        serial1 = timed([*base, "--out", str(tmp / "serial1")])
        parallel = timed([*base, "--workers", "2", "--out", str(tmp / "parallel")])
        serial2 = timed([*base, "--out", str(tmp / "serial2")])
        parallel2 = timed([*base, "--workers", "2", "--out", str(tmp / "parallel2")])
        same = (
            rows(tmp / "serial1") == rows(tmp / "parallel") == rows(tmp / "serial2")
            == rows(tmp / "parallel2")
        )  # fmt: skip
        per_run = [
            float(r["wall_s"]) for r in csv.DictReader((tmp / "serial1" / "results.csv").open())
        ]
        run_only = [
            float(r["run_wall_s"]) for r in csv.DictReader((tmp / "serial1" / "results.csv").open())
        ]
        shutil.rmtree(tmp, ignore_errors=True)
    serial = (serial1["wall_s"] + serial2["wall_s"]) / 2
    best_serial = min(serial1["wall_s"], serial2["wall_s"])
    best_parallel = min(parallel["wall_s"], parallel2["wall_s"])
    result = {
        "benchmark": "mldem sweep: 8 settling runs (120 ellipses, 4 s), serial vs --workers 2",
        "command": f"mldem sweep settle.toml {' '.join(SETS + duration)} [--workers 2]",
        "deck": DECK,
        "runs": 8,
        "quick": a.quick,
        "serial_s": [serial1, serial2],
        "workers_2_s": [parallel, parallel2],
        "speed_up_mean": round(serial / ((parallel["wall_s"] + parallel2["wall_s"]) / 2), 3),
        "speed_up_best": round(best_serial / best_parallel, 3),
        "results_identical": same,
        "serial_per_task_s": per_run,
        "serial_per_run_loop_s": run_only,
        "cpus": os.cpu_count(),
        "machine": platform.processor() or platform.machine(),
        "python": platform.python_version(),
        "date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
