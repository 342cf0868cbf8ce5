"""TOML input decks: validation messages, particle generators, building a Simulation."""

from __future__ import annotations

import copy
import itertools
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest
import shapely

from mldem.deck import (
    GeneratorBase,
    Placement,
    load_deck,
    parse_deck,
    place_particles,
    register_generator,
)
from mldem.errors import InputError
from mldem.shapes import Ellipse, FourierShape

EXAMPLES = sorted((Path(__file__).parent.parent / "examples").glob("*.toml"))

BASE = {
    "run": {"dt": 1e-4, "duration": 0.01, "record_every": 0.005},
    "contact": {"kn": 1e6, "kt": 1e6, "friction": 0.2},
    "damping": {"type": "local", "alpha": 0.7},
    "shapes": {"ell": {"type": "ellipse", "aspect": 0.5}},
    "particles": [
        {"shape": "ell", "generator": "random", "box": [0, 0, 1, 1], "count": 20, "size": 0.05}
    ],
    "walls": [
        {"type": "segment", "p0": [0, 0], "p1": [1, 0]},
        {"type": "line", "alpha": 1.5707963, "d_o": 0.0},
    ],
}


def _deck(**changes):
    raw = copy.deepcopy(BASE)
    for path, value in changes.items():
        node = raw
        keys = [int(k) if k.isdigit() else k for k in path.split("__")]
        for k in keys[:-1]:
            node = node[k]
        if value is _DELETE:
            del node[keys[-1]]
        else:
            node[keys[-1]] = value
    return raw


_DELETE = object()


def test_base_deck_is_valid():
    deck = parse_deck(_deck())
    assert deck.run.dt == 1e-4 and deck.damping.alpha == 0.7
    assert len(deck.blocks) == 1 and deck.blocks[0].count == 20


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"walls__0__p0": [1]}, "walls[0].p0: expected 2 numbers, got [1]"),
        ({"walls__1__alpha": 4.0}, "walls[1].alpha: "),
        ({"walls__0__p1": [0, 0]}, "walls[0]: p0 and p1 must differ"),
        ({"walls__0__type": "arc"}, "walls[0].type: expected one of 'segment', 'line', got 'arc'"),
        ({"walls__0__motion": [{"at": 0.5, "velocity": [0, 1]}]}, "walls[0].motion[0].at: 0.5"),
        ({"walls__0__motion": [{"at": 0.0}]}, "walls[0].motion[0]: an event needs velocity"),
        ({"run__dt": -1.0}, "run.dt: input should be greater than 0, got -1.0"),
        ({"run__dt": "fast"}, "run.dt: "),
        ({"run__record_every": 1e-6}, "run.record_every: must be >= dt"),
        ({"run__duration": _DELETE}, "run.duration: required field is missing"),
        ({"contact__kn": 0}, "contact.kn: input should be greater than 0, got 0"),
        ({"contact__mu": 0.3}, "contact.mu: unknown field (value 0.3)"),
        ({"damping__alpha": 1.2}, "damping.alpha: input should be less than 1, got 1.2"),
        ({"damping__type": "viscous"}, "damping.type: expected one of 'none', 'local'"),
        ({"shapes__ell__aspect": 0.0}, "shapes.ell.aspect: input should be greater than 0"),
        ({"shapes__ell": {"type": "fourier"}}, "shapes.ell: needs template"),
        ({"particles__0__shape": "disk"}, "particles[0].shape: unknown shape 'disk'"),
        ({"particles__0__generator": "hex"}, "particles[0].generator: expected one of"),
        ({"particles__0__count": 0}, "particles[0].count: input should be greater than 0"),
        ({"particles__0__size": [0.06, 0.04]}, "particles[0].size: expected a number or [min"),
        ({"particles__0__box": [0, 0, 1]}, "particles[0].box: expected [xmin, ymin, xmax, ymax]"),
        (
            {"tethers": [{"particle": 20, "anchor": [0, 0], "length": 1, "stiffness": 1e8}]},
            "tethers[0].particle: 20 is not a particle index",
        ),
        (
            {"particles": [{"shape": "ell", "positions": [[0, 0], [1, 1]], "sizes": [0.1]}]},
            "particles[0]: sizes has 1 entries, positions has 2",
        ),
    ],
)
def test_invalid_decks_name_the_field_and_value(changes, message):
    with pytest.raises(InputError) as info:
        parse_deck(_deck(**changes))
    assert message in str(info.value)


def test_load_deck_reports_toml_syntax_and_missing_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[run\ndt = 1\n")
    with pytest.raises(InputError, match="not valid TOML"):
        load_deck(bad)
    with pytest.raises(InputError, match="cannot read deck"):
        load_deck(tmp_path / "none.toml")


def _outline(shape, size, pos, angle, n=256):
    pts = shape.boundary(n) * size
    c, s = np.cos(angle), np.sin(angle)
    return shapely.Polygon(pts @ np.array([[c, s], [-s, c]]) + pos)


@pytest.mark.parametrize("generator", ["random", "grid"])
def test_generators_place_non_overlapping_particles_inside_the_box(generator):
    raw = _deck(
        particles__0={
            "shape": "g",
            "generator": generator,
            "box": [0.0, 0.0, 0.5, 0.4],
            "count": 25,
            "size": [0.03, 0.05],
            "angle": [0.0, 3.0],
            "seed": 3,
        },
        shapes={"g": {"type": "fourier", "template": "grain-1"}},
    )
    ((_, p),) = place_particles(parse_deck(raw))
    assert p.sizes.shape == (25,) and p.positions.shape == (25, 2) and p.angles.shape == (25,)
    assert np.all((p.sizes >= 0.03) & (p.sizes <= 0.05))
    assert np.all((p.angles >= 0.0) & (p.angles <= 3.0))
    shape = FourierShape.template("grain-1")
    outlines = [_outline(shape, *args) for args in zip(p.sizes, p.positions, p.angles, strict=True)]
    box = shapely.box(0.0, 0.0, 0.5, 0.4)
    assert all(box.contains(o) for o in outlines)
    for a, b in itertools.combinations(outlines, 2):
        assert a.intersection(b).area == 0.0


def test_generators_are_reproducible_from_the_run_seed():
    first = place_particles(parse_deck(_deck()))[0][1]
    again = place_particles(parse_deck(_deck()))[0][1]
    other = place_particles(parse_deck(_deck(run__seed=5)))[0][1]
    np.testing.assert_array_equal(first.positions, again.positions)
    assert not np.array_equal(first.positions, other.positions)


def test_generators_that_cannot_fit_say_so():
    crowded = _deck(particles__0__count=2000)
    with pytest.raises(InputError, match=r"particles\[0\]\.count: placed only \d+ of 2000"):
        place_particles(parse_deck(crowded))
    crowded["particles"][0]["generator"] = "grid"
    with pytest.raises(InputError, match=r"particles\[0\]\.count: 2000 particles at grid pitch"):
        place_particles(parse_deck(crowded))


def test_explicit_particles_and_broadcast_values():
    raw = _deck(
        particles=[
            {
                "shape": "ell",
                "positions": [[0.1, 0.2], [0.3, 0.4]],
                "sizes": 0.05,
                "angles": [0.0, 1.0],
                "velocities": [[1.0, 0.0], [0.0, -1.0]],
            }
        ]
    )
    ((_, p),) = place_particles(parse_deck(raw))
    np.testing.assert_array_equal(p.sizes, [0.05, 0.05])
    np.testing.assert_array_equal(p.positions, [[0.1, 0.2], [0.3, 0.4]])
    np.testing.assert_array_equal(p.velocities, [[1.0, 0.0], [0.0, -1.0]])
    assert p.omegas is None


def test_registered_generators_are_validated_and_used():
    class LineOfParticles(GeneratorBase):
        generator: str = "test-line"
        count: int
        spacing: float

    def place(spec, shape, rng):
        x = np.arange(spec.count) * spec.spacing
        return Placement(np.full(spec.count, 0.01), np.column_stack([x, x * 0]), x * 0)

    register_generator("test-line", LineOfParticles, place)
    block = {"shape": "ell", "generator": "test-line", "count": 3, "spacing": 0.1}
    ((_, p),) = place_particles(parse_deck(_deck(particles=[block])))
    np.testing.assert_allclose(p.positions[:, 0], [0.0, 0.1, 0.2])
    block["spacing"] = "wide"
    with pytest.raises(InputError, match=r"particles\[0\]\.spacing: "):
        parse_deck(_deck(particles=[block]))


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_example_decks_are_valid(path):
    deck = load_deck(path)
    placements = place_particles(deck)
    assert sum(len(p.sizes) for _, p in placements) > 0
    assert re.search(r"mldem run examples/\S+\.toml", path.read_text())
    assert tomllib.loads(path.read_text())["run"]["duration"] == deck.run.duration


def test_ellipse_spec_builds_the_shape():
    deck = parse_deck(_deck())
    assert deck.shapes["ell"].build() == Ellipse(0.5)


def _free_fall_deck(**changes):
    raw = _deck(damping={"type": "none"}, **changes)
    raw["walls"] = [{"type": "line", "alpha": 0.0, "d_o": -0.5}]  # floor y = -0.5, out of reach
    return raw


def test_deck_builds_and_runs_a_few_steps_in_free_fall():
    from mldem.deck import build_simulation

    sim, kwargs = build_simulation(parse_deck(_free_fall_deck()))
    assert kwargs == {"duration": 0.01, "record_every": 0.005}
    assert sim.state.n == 20 and len(sim.walls) == 1
    record = sim.run(duration=0.002, record_every=0.001)
    np.testing.assert_allclose(record.time, [0.0, 0.001, 0.002])
    t = record.time[:, None]
    # generator placement is contact-free, so every particle falls freely: y = y0 - g t^2 / 2
    np.testing.assert_allclose(record.position[:, :, 1], record.position[0, :, 1] - 9.81 * t**2 / 2)
    np.testing.assert_allclose(record.velocity[:, :, 1], -9.81 * np.broadcast_to(t, (3, 20)))
    assert all(len(c) == 0 for c in record.contacts)


def test_explicit_velocities_reach_the_simulation():
    from mldem.deck import build_simulation

    block = {
        "shape": "ell",
        "positions": [[0.2, 0.2], [0.6, 0.2]],
        "sizes": [0.05, 0.04],
        "angles": [0.3, 1.1],
        "velocities": [[1.0, 2.0], [-1.0, 0.5]],
        "omegas": [3.0, -2.0],
    }
    sim, _ = build_simulation(parse_deck(_free_fall_deck(particles=[block])))
    record = sim.run(duration=0.0, record_every=None)
    np.testing.assert_array_equal(record.position[0], block["positions"])
    np.testing.assert_array_equal(record.size, block["sizes"])
    np.testing.assert_array_equal(record.angle[0], block["angles"])
    np.testing.assert_array_equal(record.velocity[0], block["velocities"])
    np.testing.assert_array_equal(record.omega[0], block["omegas"])


def test_wall_motion_schedule_moves_then_removes_the_wall():
    from mldem.deck import build_simulation

    raw = _free_fall_deck()
    raw["walls"].append(
        {
            "type": "segment",
            "p0": [2.0, 1.0],
            "p1": [3.0, 1.0],
            "motion": [{"at": 0.001, "velocity": [0.0, -0.1]}, {"at": 0.003, "remove": True}],
        }
    )
    sim, _ = build_simulation(parse_deck(raw))
    record = sim.run(duration=0.004, record_every=0.0005)
    y = np.array([w[1, :, 1] for w in record.walls])  # both end points of the segment
    moving = (record.time > 0.0) & (record.time < 0.003 - 1e-12)
    expected = 1.0 - 0.1 * np.clip(record.time - 0.001, 0.0, None)
    np.testing.assert_allclose(y[moving], np.repeat(expected[moving, None], 2, axis=1), atol=1e-12)
    assert np.all(np.isnan(y[record.time >= 0.003 - 1e-12]))
    np.testing.assert_array_equal(record.walls[-1][0], record.walls[0][0])  # the floor stays


def test_build_simulation_uses_a_passed_resolver():
    """A resolver passed to build_simulation is the one the engine calls, and an
    exact stand-in gives the same run as the default GeometricResolver."""
    from mldem.deck import build_simulation
    from mldem.geometry import GeometricResolver
    from mldem.geometry.protocol import BatchIntoMixin

    class Counting:
        """Delegates to a GeometricResolver through the public batch methods only (the
        pair resolvers' _into methods come from BatchIntoMixin)."""

        exact_ellipse_kernel = False

        def __init__(self, shape):
            self.inner = GeometricResolver(shape)
            self.calls = 0

        def for_pair(self, s1, s2):
            inner = self.inner.for_pair(s1, s2)
            outer = self

            class Pair(BatchIntoMixin):
                def particle_particle(self, *a):
                    outer.calls += 1
                    return inner.particle_particle(*a)

                def particle_wall(self, *a):
                    outer.calls += 1
                    return inner.particle_wall(*a)

            return Pair()

        def particle_particle(self, *a):
            return self.for_pair(*self.inner.shapes).particle_particle(*a)

        def particle_wall(self, *a):
            return self.for_pair(*self.inner.shapes).particle_wall(*a)

        def particle_particle_into(self, *a):
            self.for_pair(*self.inner.shapes).particle_particle_into(*a)

        def particle_wall_into(self, *a):
            self.for_pair(*self.inner.shapes).particle_wall_into(*a)

        def counts(self):
            return {"calls": self.calls}

        def reset_counts(self):
            self.calls = 0

        def describe(self):
            return {"type": "counting"}

    raw = _deck(
        particles=[
            {
                "shape": "ell",
                "generator": "explicit",
                "sizes": 0.05,
                "angles": 0.0,
                "positions": [[0.5, 0.0175], [0.569, 0.0175]],  # on the floor, touching
            }
        ]
    )
    deck = parse_deck(raw)
    mine = Counting(Ellipse(0.5))
    sim, kwargs = build_simulation(deck, resolver=mine)
    assert sim.resolver is mine
    rec = sim.run(duration=0.005)
    assert mine.calls > 0
    ref, _ = build_simulation(deck)
    assert isinstance(ref.resolver, GeometricResolver)
    np.testing.assert_allclose(rec.position, ref.run(duration=0.005).position, rtol=0, atol=1e-12)
