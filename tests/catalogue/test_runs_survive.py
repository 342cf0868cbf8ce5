"""Issue 14, item 2: runs that survive being killed.

record.h5 streamed frame by frame (readable after SIGKILL), periodic checkpoints,
--resume continuing the same record (identical to an uninterrupted run), SIGTERM
handled like SIGINT, an existing OUT refused without --overwrite, checkpoints
signed with their deck, rotating walls resumed bit for bit.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

import mldem.deck
from mldem import cli
from mldem.engine import checkpoint as ckpt_file
from mldem.engine.recorders import RecordWriter, read_hdf5, write_hdf5

runner = CliRunner()

DECK = """
[run]
dt = 1e-4
duration = {duration}
record_every = {record_every}

[contact]
kn = {kn}
kt = 1e6
friction = 0.2

[shapes.ell]
type = "ellipse"
aspect = 0.5

[[particles]]
shape = "ell"
generator = "grid"
box = [0.0, -0.016, 0.3, 0.2]  # the bottom row pressed 0.4 mm into the floor
count = 6
size = 0.04

[[walls]]
type = "segment"
p0 = [0.0, 0.0]
p1 = [0.3, 0.0]
{motion}
[output]
checkpoint_every = {checkpoint_every}
"""

#: the floor turning about a point below it, and a line wall turning about a point on it
ROTATING = """motion = [{ at = 0.0, omega = 1.0, center = [0.15, -0.05] }]

[[walls]]
type = "line"
alpha = 1.5707963267948966
d_o = 0.0
motion = [{ at = 0.0, omega = 2.0, center = [0.0, 0.1] }, { at = 0.006, omega = -1.0 }]
"""


@pytest.fixture(autouse=True)
def _flush_every_frame(monkeypatch):
    """In-process tests inspect the file after each append: the writer then flushes at
    every append (FLUSH_SECONDS = 0). Subprocess runs keep the default interval."""
    from mldem.engine import recorders

    monkeypatch.setattr(recorders, "FLUSH_SECONDS", 0.0)


def deck_text(duration=0.01, record_every=0.001, checkpoint_every=0.0, kn=1e6, motion=""):
    return DECK.format(
        duration=duration, record_every=record_every, checkpoint_every=checkpoint_every,
        kn=kn, motion=motion,
    )  # fmt: skip


def write_deck(folder: Path, name="deck.toml", **kw) -> Path:
    path = folder / name
    path.write_text(deck_text(**kw))
    return path


def mldem_run(deck: Path, out: Path, *extra: str):
    args = ["run", str(deck), "--out", str(out), "--no-progress", *extra]
    return runner.invoke(cli.get_app(), args)


def interrupt_at(monkeypatch, step: int, signum=signal.SIGINT):
    """Make the next built simulation send itself ``signum`` after step ``step``."""
    build = mldem.deck.build_simulation

    def build_then_signal(spec):
        sim, kwargs = build(spec)

        def send(sim_):
            if sim_.step_count == step:
                os.kill(os.getpid(), signum)

        sim.add_callback(send, every_steps=1)
        return sim, kwargs

    monkeypatch.setattr(mldem.deck, "build_simulation", build_then_signal)


def crash_at(monkeypatch, step: int):
    """Make the next built simulation die (an exception, no checkpoint) after ``step``."""
    build = mldem.deck.build_simulation

    def build_then_crash(spec):
        sim, kwargs = build(spec)

        def crash(sim_):
            if sim_.step_count == step:
                raise RuntimeError("simulated crash")

        sim.add_callback(crash, every_steps=1)
        return sim, kwargs

    monkeypatch.setattr(mldem.deck, "build_simulation", build_then_crash)


def assert_records_identical(a, b, frames: int | None = None):
    """Every array of two Records equal (NaN == NaN), over their first ``frames``."""
    t = len(a.time) if frames is None else frames
    assert len(a.time) >= t and len(b.time) >= t
    for name in ("time", "position", "angle", "velocity", "omega", "wall_force"):
        np.testing.assert_array_equal(getattr(a, name)[:t], getattr(b, name)[:t], err_msg=name)
    for name in ("size", "shape_id", "density"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert set(a.energy) == set(b.energy)
    for k in a.energy:
        np.testing.assert_array_equal(a.energy[k][:t], b.energy[k][:t], err_msg=k)
    for ca, cb in zip(a.contacts[:t], b.contacts[:t], strict=True):
        for name in ("pairs", "point", "normal", "normal_force", "shear_force"):
            np.testing.assert_array_equal(getattr(ca, name), getattr(cb, name), err_msg=name)
    for wa, wb in zip(a.walls[:t], b.walls[:t], strict=True):
        np.testing.assert_array_equal(wa, wb)


def assert_files_identical(full: Path, part: Path):
    """Two record.h5 files hold the same frames, particles, deck and (counts aside) config."""
    a, b = read_hdf5(full), read_hdf5(part)
    assert len(a.time) == len(b.time)
    assert_records_identical(a, b)
    drop = ("resolver_counts", "resolver")
    assert {k: v for k, v in a.config.items() if k not in drop} == {
        k: v for k, v in b.config.items() if k not in drop
    }
    with h5py.File(full) as fa, h5py.File(part) as fb:
        assert fa.attrs["deck"] == fb.attrs["deck"]


# -- the streaming record ---------------------------------------------------------------------


def small_sim():
    deck = mldem.deck.parse_deck(tomllib.loads(deck_text(duration=0.01, motion=ROTATING)))
    return mldem.deck.build_simulation(deck)


def open_writer(sim, path):
    st = sim.state
    return RecordWriter.open(
        path, sim.config(), {"deck": "text"}, size=st.size, shape_id=st.shape_id,
        density=st.density, shapes=sim.shapes, n_walls=len(sim.walls),
    )  # fmt: skip


def test_streamed_record_equals_the_in_memory_record_and_write_hdf5(tmp_path):
    sim, kwargs = small_sim()
    writer = open_writer(sim, tmp_path / "s.h5")
    record = sim.run(**kwargs, on_frame=writer.append)
    writer.close(config=record.config)
    assert writer.frames == len(record.time) == 11
    streamed = read_hdf5(tmp_path / "s.h5")
    assert sum(len(c) for c in streamed.contacts) > 0
    assert_records_identical(streamed, record)
    assert_records_identical(streamed, read_hdf5(write_hdf5(record, tmp_path / "w.h5")))
    assert streamed.config == read_hdf5(tmp_path / "w.h5").config


def test_streamed_record_keeps_the_hdf5_layout(tmp_path):
    sim, kwargs = small_sim()
    with open_writer(sim, tmp_path / "s.h5") as writer:
        record = sim.run(**kwargs, on_frame=writer.append)
    write_hdf5(record, tmp_path / "w.h5", attrs={"deck": "text"})

    def layout(path):
        items = {}
        with h5py.File(path) as f:
            f.visititems(lambda name, obj: items.setdefault(name, dict(obj.attrs)))
            return items, set(f.attrs)

    assert layout(tmp_path / "s.h5") == layout(tmp_path / "w.h5")
    with h5py.File(tmp_path / "s.h5") as f:
        assert f["particles/position"].maxshape == (None, None, None)
        assert f["contacts/pairs"].chunks is not None
        assert f["particles/position"].compression == "gzip"


def test_a_record_cut_off_after_any_flush_reads_the_frames_flushed(tmp_path):
    """A copy of the file taken right after each flush is what a SIGKILL leaves (the
    writer flushes at every append when FLUSH_SECONDS is 0)."""
    sim, kwargs = small_sim()
    writer = open_writer(sim, tmp_path / "s.h5")
    copies = []

    def append_and_copy(frame):
        writer.append(frame)
        copies.append((tmp_path / f"cut{len(copies)}.h5", writer.frames))
        copies[-1][0].write_bytes((tmp_path / "s.h5").read_bytes())

    record = sim.run(**kwargs, on_frame=append_and_copy)
    for path, frames in copies:
        cut = read_hdf5(path)
        assert len(cut.time) == frames
        assert_records_identical(cut, record, frames)


def test_a_frame_half_written_when_killed_is_left_out(tmp_path):
    sim, kwargs = small_sim()
    writer = open_writer(sim, tmp_path / "s.h5")
    record = sim.run(**kwargs, on_frame=writer.append)
    # the next frame's contacts, walls and positions appended, but not its time
    f = writer._f
    for name in ("contacts/offsets", "walls/offsets", "particles/position", "energy/kinetic"):
        ds = f[name]
        ds.resize(ds.shape[0] + 1, axis=0)
    f.flush()
    (tmp_path / "cut.h5").write_bytes((tmp_path / "s.h5").read_bytes())
    cut = read_hdf5(tmp_path / "cut.h5")
    assert len(cut.time) == len(record.time)
    assert_records_identical(cut, record)


# -- SIGKILL, SIGTERM (real processes) -------------------------------------------------------


def spawn(deck: Path, out: Path) -> subprocess.Popen:
    code = "from mldem.cli import main; main()"
    args = [sys.executable, "-c", code, "run", str(deck), "--out", str(out), "--no-progress"]
    return subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def wait_for(proc, cond, timeout=120.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        assert proc.poll() is None, f"run ended first: {proc.communicate()}"
        try:
            if cond():
                return
        except (OSError, KeyError, ValueError):
            pass  # the file is being created
        time.sleep(0.02)
    proc.kill()
    pytest.fail("condition not reached")


def frames_in(path: Path) -> int:
    return len(read_hdf5(path).time) if path.is_file() else 0


@pytest.fixture(scope="module")
def long_deck(tmp_path_factory):
    """A run long enough to be killed mid-way (3000 steps, a frame every 10), with a
    checkpoint every 100 steps, and its uninterrupted record."""
    folder = tmp_path_factory.mktemp("long")
    deck = write_deck(folder, duration=0.3, checkpoint_every=0.01, motion=ROTATING)
    result = mldem_run(deck, folder / "full")
    assert result.exit_code == 0, result.output
    return deck, folder / "full" / "record.h5"


@pytest.mark.parametrize("min_frames", [3, 40])
def test_sigkill_leaves_a_readable_record_of_the_frames_flushed(long_deck, tmp_path, min_frames):
    deck, full = long_deck
    out = tmp_path / "out"
    proc = spawn(deck, out)
    wait_for(proc, lambda: frames_in(out / "record.h5") >= min_frames)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert proc.returncode == -signal.SIGKILL
    cut = read_hdf5(out / "record.h5")
    assert len(cut.time) >= min_frames
    assert_records_identical(cut, read_hdf5(full), len(cut.time))


def test_sigkill_at_random_moments_mid_write_never_corrupts_the_record(tmp_path):
    """A frame every step: the writer is nearly always inside an HDF5 write when killed."""
    deck = write_deck(tmp_path, duration=0.3, record_every=1e-4)
    rng = np.random.default_rng(14)
    for i in range(3):
        out = tmp_path / f"out{i}"
        proc = spawn(deck, out)
        wait_for(proc, lambda out=out: frames_in(out / "record.h5") >= 2)
        time.sleep(rng.uniform(0.0, 0.3))
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        cut = read_hdf5(out / "record.h5")
        assert len(cut.time) >= 2
        np.testing.assert_allclose(np.diff(cut.time), 1e-4, rtol=1e-9)
        assert len(cut.contacts) == len(cut.walls) == len(cut.position) == len(cut.time)


def test_sigterm_exits_130_with_a_checkpoint_and_the_record_flushed(long_deck, tmp_path):
    deck, full = long_deck
    out = tmp_path / "out"
    proc = spawn(deck, out)
    wait_for(proc, lambda: frames_in(out / "record.h5") >= 5)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == cli.EXIT_INTERRUPTED, err
    assert "interrupted (SIGTERM) at t = " in err and "checkpoint saved to" in err
    assert "Traceback" not in err
    meta = ckpt_file.read_meta(out / cli.CHECKPOINT_NAME)
    step = meta["step_count"]
    cut = read_hdf5(out / "record.h5")  # closed cleanly: readable, frames up to the step
    assert cut.time[-1] == pytest.approx((step // 10) * 1e-3)
    assert_records_identical(cut, read_hdf5(full), len(cut.time))


def test_resume_after_sigkill_from_a_periodic_checkpoint_gives_the_uninterrupted_record(
    long_deck, tmp_path
):
    deck, full = long_deck
    out = tmp_path / "out"
    proc = spawn(deck, out)

    def past_a_periodic_checkpoint():  # the record is written up to it before it is saved
        step = ckpt_file.read_meta(out / cli.CHECKPOINT_NAME)["step_count"]
        return step >= 200 and frames_in(out / "record.h5") * 10 >= step

    wait_for(proc, past_a_periodic_checkpoint)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    step = ckpt_file.read_meta(out / cli.CHECKPOINT_NAME)["step_count"]
    assert step % 100 == 0 and step > 0  # a periodic checkpoint
    assert read_hdf5(out / "record.h5").time[-1] >= step * 1e-4
    result = mldem_run(deck, out, "--resume", str(out / cli.CHECKPOINT_NAME))
    assert result.exit_code == 0, result.output
    assert_files_identical(full, out / "record.h5")


# -- resume appends to the record (in process) -----------------------------------------------


@pytest.fixture(scope="module")
def short_runs(tmp_path_factory):
    """The uninterrupted records of the short deck, without and with rotating walls."""
    folder = tmp_path_factory.mktemp("short")
    out = {}
    for name, motion in (("plain", ""), ("rotating", ROTATING)):
        deck = write_deck(folder, f"{name}.toml", checkpoint_every=0.004, motion=motion)
        result = mldem_run(deck, folder / name)
        assert result.exit_code == 0, result.output
        out[name] = (deck, folder / name / "record.h5")
    return out


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
@pytest.mark.parametrize("step", [37, 40])  # between frames, on a frame and a checkpoint
def test_resume_after_a_signal_gives_the_uninterrupted_record(
    short_runs, tmp_path, monkeypatch, signum, step
):
    deck, full = short_runs["plain"]
    out = tmp_path / "out"
    with monkeypatch.context() as m:
        interrupt_at(m, step, signum)
        result = mldem_run(deck, out)
    assert result.exit_code == cli.EXIT_INTERRUPTED, result.output
    assert f"interrupted ({signal.Signals(signum).name}) at t = " in result.output
    assert read_hdf5(out / "record.h5").time[-1] == pytest.approx((step // 10) * 1e-3)
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL  # the run put it back
    result = mldem_run(deck, out, "--resume", str(out / cli.CHECKPOINT_NAME))
    assert result.exit_code == 0, result.output
    assert_files_identical(full, out / "record.h5")
    summary = json.loads((out / "summary.json").read_text())
    assert summary["records"] == 11 and summary["steps"] == 100 - step


def test_resume_drops_the_frames_written_after_the_last_checkpoint(
    short_runs, tmp_path, monkeypatch
):
    deck, full = short_runs["plain"]
    out = tmp_path / "out"
    with monkeypatch.context() as m:
        crash_at(m, 75)  # periodic checkpoints at steps 40 and 80: the last is at 40
        with pytest.raises(RuntimeError, match="simulated crash"):
            runner.invoke(cli.get_app(), ["run", str(deck), "-o", str(out), "--no-progress"],
                          catch_exceptions=False)  # fmt: skip
    assert ckpt_file.read_meta(out / cli.CHECKPOINT_NAME)["step_count"] == 40
    assert read_hdf5(out / "record.h5").time[-1] == pytest.approx(0.007)
    result = mldem_run(deck, out, "--resume", str(out / cli.CHECKPOINT_NAME))
    assert result.exit_code == 0, result.output
    assert_files_identical(full, out / "record.h5")


@pytest.mark.parametrize("step", [37, 73])
def test_rotating_wall_resume_is_bit_exact(short_runs, tmp_path, monkeypatch, step):
    deck, full = short_runs["rotating"]
    a = read_hdf5(full)
    assert np.nanmax(np.abs(a.walls[-1] - a.walls[0])) > 1e-3  # both walls turned
    out = tmp_path / "out"
    with monkeypatch.context() as m:
        interrupt_at(m, step)
        assert mldem_run(deck, out).exit_code == cli.EXIT_INTERRUPTED
    result = mldem_run(deck, out, "--resume", str(out / cli.CHECKPOINT_NAME))
    assert result.exit_code == 0, result.output
    assert_files_identical(full, out / "record.h5")


def test_resume_from_another_folder_starts_a_new_record_at_the_checkpoint(
    short_runs, tmp_path, monkeypatch
):
    deck, full = short_runs["plain"]
    with monkeypatch.context() as m:
        interrupt_at(m, 37)
        assert mldem_run(deck, tmp_path / "part").exit_code == cli.EXIT_INTERRUPTED
    ckpt = tmp_path / "part" / cli.CHECKPOINT_NAME
    result = mldem_run(deck, tmp_path / "rest", "--resume", str(ckpt))
    assert result.exit_code == 0, result.output
    rest, a = read_hdf5(tmp_path / "rest" / "record.h5"), read_hdf5(full)
    assert rest.time[0] == pytest.approx(0.0037)
    np.testing.assert_array_equal(rest.position[1:], a.position[4:])


# -- an existing OUT, signatures --------------------------------------------------------------


@pytest.mark.parametrize("held", ["summary.json", "record.h5", "checkpoint.npz"])
def test_out_holding_a_run_is_refused_without_overwrite(tmp_path, held):
    deck = write_deck(tmp_path)
    out = tmp_path / "out"
    out.mkdir()
    (out / held).write_text("an earlier run")
    result = mldem_run(deck, out)
    assert result.exit_code == 2
    assert result.output.strip() == (
        f"error: {str(out)!r} already holds a run ({held}); pass --overwrite to replace it "
        f"or --resume {out / cli.CHECKPOINT_NAME} to continue it"
    )
    assert [p.name for p in out.iterdir()] == [held]
    assert (out / held).read_text() == "an earlier run"


def test_overwrite_replaces_the_old_outputs(short_runs, tmp_path):
    deck, full = short_runs["plain"]
    out = tmp_path / "out"
    assert mldem_run(deck, out).exit_code == 0
    (out / "vtk").mkdir()
    (out / "vtk" / "particles_00099.vtu").write_text("old")
    result = mldem_run(deck, out, "--overwrite")
    assert result.exit_code == 0, result.output
    assert not (out / "vtk").exists()  # the deck writes no VTK: the old files are gone
    assert_files_identical(full, out / "record.h5")


def test_a_failing_run_touches_nothing_in_an_existing_out(tmp_path):
    deck = write_deck(tmp_path)
    out = tmp_path / "out"
    assert mldem_run(deck, out).exit_code == 0
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    bad = write_deck(tmp_path, "stiff.toml", kn=1e12)  # dt above the safe limit
    result = mldem_run(bad, out, "--overwrite")
    assert result.exit_code == 2 and result.output.startswith("error: dt = ")
    assert len(result.output.strip().splitlines()) == 1
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before


def test_resume_refuses_another_decks_checkpoint_naming_both_signatures(tmp_path):
    from mldem.deck.build import deck_signature

    deck = write_deck(tmp_path)
    out = tmp_path / "out"
    assert mldem_run(deck, out).exit_code == 0
    other = write_deck(tmp_path, "other.toml", duration=0.02, kn=2e6)  # same walls
    ckpt = out / cli.CHECKPOINT_NAME
    before = (out / "record.h5").read_bytes()
    result = mldem_run(other, out, "--resume", str(ckpt))
    assert result.exit_code == 2
    mine = deck_signature(mldem.deck.load_deck(other))[:12]
    theirs = deck_signature(mldem.deck.load_deck(deck))[:12]
    assert result.output.strip() == (
        f"error: checkpoint {str(ckpt)!r} belongs to another deck (signature {theirs}, "
        f"this deck's {mine})"
    )
    assert (out / "record.h5").read_bytes() == before
    # run.duration and [output] are not part of the signature: a longer run continues
    longer = write_deck(tmp_path, "longer.toml", duration=0.02, checkpoint_every=0.005)
    assert mldem_run(longer, out, "--resume", str(ckpt)).exit_code == 0
    assert len(read_hdf5(out / "record.h5").time) == 21


def test_resume_accepts_an_unsigned_checkpoint_with_a_warning(short_runs, tmp_path, monkeypatch):
    deck, full = short_runs["plain"]
    out = tmp_path / "out"
    with monkeypatch.context() as m:
        interrupt_at(m, 37)
        assert mldem_run(deck, out).exit_code == cli.EXIT_INTERRUPTED
    ckpt = out / cli.CHECKPOINT_NAME
    meta, arrays = ckpt_file.read(ckpt)
    del meta["deck_signature"], meta["format"]
    ckpt_file.write(ckpt, meta, arrays)  # as written before signatures
    result = mldem_run(deck, out, "--resume", str(ckpt))
    assert result.exit_code == 0, result.output
    warnings = [line for line in result.output.splitlines() if line.startswith("warning:")]
    assert warnings == [
        f"warning: checkpoint {str(ckpt)!r} carries no deck signature (written before "
        "signatures); resuming without checking that it belongs to this deck"
    ]
    assert_files_identical(full, out / "record.h5")


def test_checkpoint_every_shorter_than_dt_is_refused(tmp_path):
    deck = write_deck(tmp_path, checkpoint_every=1e-5)
    result = mldem_run(deck, tmp_path / "out")
    assert result.exit_code == 2
    assert result.output.strip() == (
        "error: output.checkpoint_every must be 0 or >= run.dt, got 1e-05"
    )
    assert not (tmp_path / "out").exists()
