"""mldem sweep on a real dask.distributed cluster on 127.0.0.1: a LocalCluster, and a
scheduler and workers started as `dask scheduler` / `dask worker` processes."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from mldem import cli
from mldem.errors import InputError
from mldem.experiments import sweep, sweep_plot

runner = CliRunner()

#: 12 ellipses on a grid falling onto a floor for 150 steps (the run is ~1 s; the
#: child's start ~3 s)
DECK = """
[run]
dt = 1e-4
duration = 0.015
record_every = 0.005
seed = 1

[contact]
kn = 1e6
kt = 1e6
friction = 0.2

[damping]
type = "local"
alpha = 0.7

[shapes.ell]
type = "ellipse"
aspect = 0.5

[[particles]]
shape = "ell"
generator = "grid"
box = [0.0, 0.0, 0.4, 0.3]
count = 12
size = [0.03, 0.045]
angle = [0.0, 3.14159]

[[walls]]
type = "segment"
p0 = [0.0, 0.0]
p1 = [0.4, 0.0]
"""
SETS = ["--set", "contact.friction=0.1,0.4", "--seeds", "1,2"]
#: columns that measure time, not the run
TIMES = ("wall_s", "run_wall_s")


@pytest.fixture(scope="module")
def deck(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("deck") / "tiny.toml"
    path.write_text(DECK)
    return path


def invoke(*args: str):
    return runner.invoke(cli.get_app(), [str(a) for a in args])


def rows(folder: Path) -> list[dict]:
    with (folder / "results.csv").open() as fh:
        return [{k: v for k, v in r.items() if k not in TIMES} for r in csv.DictReader(fh)]


@pytest.fixture(scope="module")
def scheduler_processes(tmp_path_factory):
    """A `dask scheduler` and two `dask worker` processes (no nanny) on 127.0.0.1:
    (address, worker processes); stopped at the end of the module."""
    folder = tmp_path_factory.mktemp("cluster")
    info = folder / "scheduler.json"
    dask = str(Path(sys.executable).parent / "dask")
    env = {**os.environ, "NUMBA_NUM_THREADS": "1"}
    procs = [
        subprocess.Popen(
            [dask, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
             "--scheduler-file", str(info)],
            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        )
    ]  # fmt: skip
    try:
        for _ in range(300):
            if info.is_file() and info.read_text().strip():
                break
            time.sleep(0.1)
        address = json.loads(info.read_text())["address"]
        workers = [
            subprocess.Popen(
                [dask, "worker", address, "--nthreads", "1", "--no-nanny", "--no-dashboard",
                 "--host", "127.0.0.1", "--name", f"w{i}"],
                env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            )
            for i in range(2)
        ]  # fmt: skip
        procs += workers
        from distributed import Client

        with Client(address, timeout=30) as c:
            c.wait_for_workers(2, timeout=60)
        yield address, workers
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()


# -- validation ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "option, needle",
    [
        ("contact.frction=0.1,0.2", "contact.frction: unknown field"),
        ("contact.friction=0.1,-1", "contact.friction"),
        ("shapes.rock.aspect=0.5", "the deck has no 'shapes.rock'"),
        ("particles.3.count=4", "expected an index 0..0"),
        ("contact.friction", "expected KEY=V1,V2"),
        ("resolver.model=no-such-model", "resolver.model"),
    ],
)
def test_bad_key_or_value_is_one_line_before_anything_runs(deck, tmp_path, option, needle):
    out = tmp_path / "out"
    r = invoke("sweep", deck, "--set", option, "--out", out, "--no-progress")
    assert r.exit_code == 2, r.output
    lines = [x for x in r.output.splitlines() if x.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: --set"), r.output
    assert needle in lines[0]
    assert not out.exists()


def test_bad_seeds_and_options(deck, tmp_path):
    for args, needle in [
        (["--seeds", "3-1"], "--seeds"),
        (["--seeds", "1,x"], "--seeds"),
        (["--seeds", "1", "--set", "run.seed=1,2"], "exclude each other"),
        (["--seeds", "1", "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], "exclude"),
        (["--seeds", "1", "--workers", "0"], "--workers must be >= 1"),
    ]:
        r = invoke("sweep", deck, *args, "--out", tmp_path / "o", "--no-progress")
        assert r.exit_code == 2 and "error: " in r.output and needle in r.output, r.output
        assert len(r.output.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()


def test_unreachable_scheduler_is_one_line_and_writes_nothing(deck, tmp_path, monkeypatch):
    from mldem import cluster

    monkeypatch.setattr(cluster, "CONNECT_TIMEOUT_S", 1)
    out = tmp_path / "o"
    r = invoke("sweep", deck, "--seeds", "1", "--scheduler", "tcp://127.0.0.1:1", "--out", out,
               "--no-progress")  # fmt: skip
    assert r.exit_code == 2, r.output
    lines = [x for x in r.output.splitlines() if x.strip()]
    assert len(lines) == 1 and "--scheduler 'tcp://127.0.0.1:1': cannot connect" in lines[0]
    assert not out.exists()


def test_variants_product_ids_and_toml(deck):
    raw = sweep.load_raw(deck)
    sets = sweep.parse_sets(["contact.friction=0.1,0.4", "shapes.ell.aspect=0.5,0.7,1"])
    vs = sweep.variants(raw, sets, [1, 2], deck.parent)
    assert len(vs) == 12 and len({v.run_id for v in vs}) == 12
    assert [v.params["run.seed"] for v in vs[:4]] == [1, 2, 1, 2]  # seeds innermost
    v = vs[5]  # friction 0.1, aspect 1 (integer in the TOML), seed 2
    assert v.raw["contact"]["friction"] == 0.1 and v.raw["shapes"]["ell"]["aspect"] == 1
    assert raw["contact"]["friction"] == 0.2  # the deck itself is untouched
    again = sweep.variants(raw, sets, [1, 2], deck.parent)
    assert [x.run_id for x in again] == [x.run_id for x in vs]  # ids are stable
    # the written variant reads back as the same deck and validates
    import tomllib

    from mldem.deck import parse_deck

    assert tomllib.loads(sweep.to_toml(v.raw)) == v.raw
    parse_deck(tomllib.loads(sweep.to_toml(v.raw)))
    geo_net = sweep.variants(raw, sweep.parse_sets(["resolver.model=geo,ellipse-0.5"]), None, None)
    assert [x.raw.get("resolver", {}).get("type") for x in geo_net] == ["geo", "net"]
    assert sweep.split_values('a,[1, 2],"x,y"') == ["a", "[1, 2]", '"x,y"']
    assert sweep.parse_seeds("1-3,7,2") == [1, 2, 3, 7]
    with pytest.raises(InputError):
        sweep.variants(raw, sweep.parse_sets(["contact.kn=1e6,1000000.0"]), None, None)


# -- running ------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def local_run(deck, tmp_path_factory) -> Path:
    """The 2x2 sweep on a LocalCluster of 2 workers."""
    out = tmp_path_factory.mktemp("local") / "sweep"
    r = invoke("sweep", deck, *SETS, "--workers", 2, "--out", out, "--no-progress")
    assert r.exit_code == 0, r.output
    return out


def test_local_cluster_sweep_outputs(local_run):
    table = rows(local_run)
    assert len(table) == 4
    assert [r["status"] for r in table] == ["ok"] * 4
    assert [(r["contact.friction"], r["run.seed"]) for r in table] == [
        ("0.1", "1"), ("0.1", "2"), ("0.4", "1"), ("0.4", "2"),
    ]  # fmt: skip
    for r in table:
        folder = local_run / r["run_id"]
        assert (folder / "summary.json").is_file() and (folder / "record.h5").is_file()
        assert sweep.finished_row(folder)["run_id"] == r["run_id"]
        deck_run = json.loads((folder / "summary.json").read_text())
        assert int(r["particles"]) == deck_run["particles"] == 12
        assert float(r["mean_coordination"]) >= 0
        energies = deck_run["final_energy_J_per_m"]
        assert float(r["energy_kinetic_J_per_m"]) == energies["kinetic"]
    # the seeds change the placement, the friction the dynamics
    assert table[0]["energy_kinetic_J_per_m"] != table[1]["energy_kinetic_J_per_m"]
    assert not (local_run / sweep.WORK_DIR).exists()


def test_scheduler_processes_give_identical_results(deck, local_run, scheduler_processes, tmp_path):
    address, _ = scheduler_processes
    out = tmp_path / "sweep"
    r = invoke("sweep", deck, *SETS, "--scheduler", address, "--out", out, "--no-progress")
    assert r.exit_code == 0, r.output
    assert rows(out) == rows(local_run)


def test_rerun_skips_finished_runs_and_reruns_a_missing_one(deck, local_run):
    before = {p.name: p.stat().st_mtime_ns for p in local_run.glob("*/result.json")}
    r = invoke("sweep", deck, *SETS, "--out", local_run, "--no-progress", "--plot", "steps")
    assert r.exit_code == 0, r.output
    assert "0 ran, 4 skipped" in r.output
    assert (local_run / "sweep_steps.png").stat().st_size > 0
    assert {p.name: p.stat().st_mtime_ns for p in local_run.glob("*/result.json")} == before
    expected = rows(local_run)
    victim = expected[2]["run_id"]
    (local_run / victim / "result.json").unlink()
    r = invoke("sweep", deck, *SETS, "--out", local_run, "--no-progress")  # serial this time
    assert r.exit_code == 0 and "1 ran, 3 skipped" in r.output, r.output
    assert rows(local_run) == expected  # serial == 2 workers


def test_failed_run_is_recorded_and_the_others_go_on(deck, tmp_path):
    out = tmp_path / "sweep"
    # kn = 1e13 puts the critical time step far below dt: that run fails at its start
    r = invoke("sweep", deck, "--set", "contact.kn=1e13,1e6", "--out", out, "--no-progress")
    assert r.exit_code == 0, r.output
    table = rows(out)
    assert [t["status"] for t in table] == ["failed", "ok"]
    assert (
        "time step" in table[0]["error"] and "mldem run exited with status 2" in table[0]["error"]
    )
    assert table[1]["error"] == "" and table[1]["particles"] == "12"
    assert "1 failed" in r.output
    assert not (out / table[0]["run_id"] / "summary.json").exists()


def test_sweep_plot(local_run, tmp_path):
    data = sweep_plot.series(
        sweep.read_results(local_run), "energy_kinetic_J_per_m", "contact.friction"
    )
    ((label, pts),) = data.items()
    assert [p[0] for p in pts] == ["0.1", "0.4"] and [p[3] for p in pts] == [2, 2]
    r = invoke("sweep-plot", local_run, "mean_coordination", "--x", "contact.friction",
               "--out", tmp_path / "f.png")  # fmt: skip
    assert r.exit_code == 0 and (tmp_path / "f.png").stat().st_size > 0, r.output
    r = invoke("sweep-plot", local_run, "nope", "--x", "contact.friction")
    assert r.exit_code == 2 and "not a column" in r.output


def test_dataset_on_cluster_is_bit_identical(scheduler_processes, tmp_path, monkeypatch):
    """mldem dataset --scheduler labels in chunks on the `dask worker` processes; the
    arrays equal make_dataset's serial ones bit for bit (NaN where apart included)."""
    import numpy as np

    from mldem import Ellipse
    from mldem.ml import sampling

    address, _ = scheduler_processes
    monkeypatch.setattr(sampling, "CLUSTER_CHUNK", 700)  # several chunks per set
    out = tmp_path / "ds"
    r = invoke("dataset", "--shape", "ellipse:0.5", "--pp", 3000, "--pw", 1000, "--seed", 4,
               "--scheduler", address, "--out", out)  # fmt: skip
    assert r.exit_code == 0, r.output
    got = sampling.Dataset.load(out)
    ref = sampling.make_dataset(Ellipse(0.5), sampling.SamplingConfig(3000, 1000, 2.0, 4))
    for name in ("pp_raw", "pp_status", "pp_targets", "pw_raw", "pw_status", "pw_targets"):
        a, b = getattr(got, name), getattr(ref, name)
        assert a.shape == b.shape and a.dtype == b.dtype
        assert np.array_equal(a, b, equal_nan=a.dtype.kind == "f"), name
    assert 0 < got.pp_status.sum() < len(got.pp_status)  # both kinds of sample present


def test_killed_worker_task_is_retried(deck, scheduler_processes, tmp_path):
    """SIGKILL a `dask worker` while it runs a task: the scheduler gives the task to the
    other worker and every run finishes."""
    from distributed import Client

    address, workers = scheduler_processes
    out = tmp_path / "sweep"
    args = ["--set", "contact.friction=0.15,0.25", "--scheduler", address, "--out", out]
    result = {}
    t = threading.Thread(
        target=lambda: result.update(r=invoke("sweep", deck, *args, "--no-progress"))
    )
    killed = None
    with Client(address, timeout=30) as c:
        pids = c.run(os.getpid)  # worker address -> pid
        t.start()
        deadline = time.monotonic() + 60
        while killed is None and time.monotonic() < deadline:
            busy = {w: ks for w, ks in c.processing().items() if ks}
            for w, _ in busy.items():
                if any(p.pid == pids.get(w) for p in workers):
                    time.sleep(0.5)  # mid-run
                    os.kill(pids[w], signal.SIGKILL)
                    killed = w
                    break
            time.sleep(0.05)
        t.join(timeout=120)
    assert killed is not None, "no task was seen running"
    r = result["r"]
    assert r.exit_code == 0, r.output
    table = rows(out)
    assert [x["status"] for x in table] == ["ok", "ok"], table
    for x in table:
        assert (out / x["run_id"] / "record.h5").is_file()


# -- realizations -------------------------------------------------------------------------------


def test_realization_statistics_and_options(tmp_path):
    import numpy as np

    from mldem.experiments import realizations

    rows_ = [
        {"resolver": "GeoDEM", "seed": s, "status": "ok", "repose.angle_of_repose_deg": a,
         "packing.packing_fraction": p}
        for s, a, p in [(3, 20.0, 0.81), (4, 24.5, 0.80), (5, 19.1, 0.83)]
    ] + [{"resolver": "GeoDEM", "seed": 6, "status": "failed", "error": "x"}]  # fmt: skip
    s = realizations.summarize(rows_)
    angle = s["repose"]["GeoDEM"]["angle_of_repose_deg"]
    assert angle["n"] == 3 and angle["mean"] == pytest.approx(np.mean([20.0, 24.5, 19.1]))
    assert angle["std"] == pytest.approx(np.std([20.0, 24.5, 19.1], ddof=1))
    assert s["packing"]["GeoDEM"]["packing_fraction"]["max"] == 0.83
    assert s["repose"]["GeoDEM"]["failed"] == 1 and s["repose"]["GeoDEM"]["seeds"] == [3, 4, 5]
    assert realizations.seeds_of(realizations.STAGES["repose"], 4) == [3, 4, 5, 6]
    with pytest.raises(InputError, match="no random placement"):
        realizations.run(["pendulum"], tmp_path, "geo", 2, True)
    with pytest.raises(InputError, match="--realizations must be >= 1"):
        realizations.seeds_of(realizations.STAGES["repose"], 0)
    r = invoke("experiment", "repose", "--workers", 2, "--out", tmp_path / "x")
    assert r.exit_code == 2 and "only with --realizations" in r.output, r.output
    r = invoke("paper", "--quick", "--workers", 2, "--out", tmp_path / "p")
    assert r.exit_code == 2 and "only with --realizations" in r.output, r.output


@pytest.mark.slow
def test_packing_realizations_on_a_local_cluster(tmp_path):
    """Two quick GeoDEM packings (seeds 3, 4) on two workers; the seed-3 one is the quick
    packing experiment's own run, number for number."""
    import numpy as np

    from mldem.experiments import packing

    out = tmp_path / "packing"
    r = invoke("experiment", "packing", "--quick", "--resolver", "geo", "--realizations", 2,
               "--workers", 2, "--out", out)  # fmt: skip
    assert r.exit_code == 0, r.output
    assert "packing GeoDEM packing_fraction:" in r.output
    table = list(csv.DictReader((out / "realizations" / "results.csv").open()))
    assert [(t["seed"], t["status"]) for t in table] == [("3", "ok"), ("4", "ok")]
    phi = [float(t["packing.packing_fraction"]) for t in table]
    assert phi[0] != phi[1]
    summary = json.loads((out / "realizations" / "summary.json").read_text())
    stat = summary["by_experiment"]["packing"]["GeoDEM"]["packing_fraction"]
    assert stat["mean"] == pytest.approx(np.mean(phi)) and stat["n"] == 2
    single = packing.run("geo", tmp_path / "single", quick=True)["runs"]["GeoDEM"]
    assert single["packing_fraction"] == pytest.approx(phi[0], rel=0, abs=0)
    assert float(table[0]["packing.mean_coordination"]) == single["mean_coordination"]


@pytest.mark.slow
def test_repose_deck_sweep_measures_the_angle(tmp_path):
    """The committed repose deck (its packing state found beside the deck) for 1 s: the
    heap has spread, so each row has a finite angle of repose."""
    import math

    deck = Path(__file__).parent.parent / "examples" / "repose.toml"
    out = tmp_path / "rep"
    r = invoke("sweep", deck, "--set", "run.duration=1.0", "--set", "contact.friction=0.1,0.4",
               "--out", out, "--no-progress")  # fmt: skip
    assert r.exit_code == 0, r.output
    table = rows(out)
    assert [t["status"] for t in table] == ["ok", "ok"], table
    angles = [float(t["angle_of_repose_deg"]) for t in table]
    assert all(math.isfinite(a) and 0 < a < 90 for a in angles), table
    assert all(t["particles"] == "500" for t in table)


_PROBE = """
import json, os
import mldem  # as the mldem command does: a spawned worker re-imports this module first
from mldem.cluster import open_client

def probe(_):
    import numba
    return os.environ.get("NUMBA_NUM_THREADS"), numba.config.NUMBA_NUM_THREADS

if __name__ == "__main__":
    with open_client(workers=1) as client:
        print(json.dumps(client.submit(probe, 0).result()))
"""


def test_local_cluster_workers_start_with_one_numba_thread(tmp_path):
    """``--workers N``: NUMBA_NUM_THREADS=1 is set before the worker process starts. A
    spawned worker re-imports the main module (the ``mldem`` command: numba with it), so
    with the Nanny's env= alone numba's config had read the machine's core count, and the
    first kernel compiled in a worker reloaded it and failed ("Cannot set
    NUMBA_NUM_THREADS ... once the threads have been launched")."""
    script = tmp_path / "probe.py"
    script.write_text(_PROBE)
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_NUM_THREADS"}
    done = subprocess.run(
        [sys.executable, str(script)], env=env, capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert json.loads(done.stdout.strip().splitlines()[-1]) == ["1", 1]
