"""Building a Simulation from a validated deck: particles, walls and their motion
events, tethers, the contact law and the resolver; resuming from a checkpoint."""

from __future__ import annotations

import hashlib
import json
import warnings
from pathlib import Path

import numpy as np

from ..errors import InputError
from .generators import GENERATORS, Placement
from .schema import (
    CONTACT_LAWS,
    Deck,
    LocalDampingSpec,
    SegmentWallSpec,
    WallEvent,
    spec_shapes,
)


def place_particles(deck: Deck) -> list[tuple[str, Placement]]:
    """Run every particle block's generator: (shape name, Placement) per block, in order.

    Block i draws from ``default_rng(seed)`` if it sets ``seed``, else from
    ``default_rng([run.seed, i])``.
    """
    shapes = {name: spec.build() for name, spec in deck.shapes.items()}
    out = []
    for i, block in enumerate(deck.blocks):
        seed = getattr(block, "seed", None)
        rng = np.random.default_rng(seed if seed is not None else [deck.run.seed, i])
        try:
            placement = GENERATORS[block.generator].place(block, shapes[block.shape], rng)
        except InputError as exc:
            raise InputError(f"particles[{i}].{exc}") from None
        out.append((block.shape, placement))
    return out


def build_simulation(deck: Deck, resolver=None):
    """Build the Simulation a deck describes, on the resolver of its ``[resolver]`` table.

    resolver: a contact resolver (``geometry.protocol.Resolver``) to run on instead
    (the experiments pass the GeoDEM / NetDEM resolvers they compare). Returns
    ``(sim, run_kwargs)``; ``sim.run(**run_kwargs)`` runs the deck.
    """
    from .. import engine

    damping = (
        engine.LocalDamping(deck.damping.alpha)
        if isinstance(deck.damping, LocalDampingSpec)
        else None
    )
    sim = engine.Simulation(
        resolver=make_resolver(deck) if resolver is None else resolver,
        dt=deck.run.dt,
        gravity=deck.run.gravity,
        contact=contact_law(deck),
        damping=damping,
    )
    for i, (block, (name, p)) in enumerate(zip(deck.blocks, place_particles(deck), strict=True)):
        library = spec_shapes(deck.shapes[name])
        if len(library) == 1:
            _add(sim, library[0], p, block.density)
            continue
        which = library_assignment(len(p.sizes), len(library), deck.run.seed, i)
        for k, shape in enumerate(library):
            if np.any(which == k):
                _add(sim, shape, p, block.density, which == k)
    for spec in deck.walls:
        wall = (
            engine.Wall.segment(spec.p0, spec.p1)
            if isinstance(spec, SegmentWallSpec)
            else engine.Wall.line(spec.alpha, spec.d_o)
        )
        sim.add_wall(wall)
    schedule_wall_events(sim, deck)
    for t in deck.tethers:
        sim.add_tether(t.particle, anchor=t.anchor, length=t.length, stiffness=t.stiffness)
    return sim, {"duration": deck.run.duration, "record_every": deck.run.record_every}


def contact_law(deck: Deck):
    """The engine's contact law of ``[contact]``: LinearSpring (type "linear") or
    AreaSpring (type "area"), with the table's kn, kt, friction and damping_ratio."""
    from .. import engine

    c = deck.contact
    law = getattr(engine, CONTACT_LAWS[c.type])
    return law(kn=c.kn, kt=c.kt, friction=c.friction, damping_ratio=c.damping_ratio)


def _add(sim, shape, p: Placement, density: float, mask=None) -> None:
    """Add the particles of placement ``p`` (those of ``mask``) with ``shape``."""
    m = slice(None) if mask is None else mask
    sim.add_particles(
        shape,
        p.sizes[m],
        p.positions[m],
        p.angles[m],
        density=density,
        velocities=None if p.velocities is None else p.velocities[m],
        omegas=None if p.omegas is None else p.omegas[m],
    )


def library_assignment(n: int, n_shapes: int, seed: int, block: int) -> np.ndarray:
    """Shape index (n,) of each particle of block ``block`` drawing from a library of
    ``n_shapes``: every shape n // n_shapes or one more times, in a random order from
    ``default_rng([seed, block, 1])`` (independent of the block's placement stream)."""
    rng = np.random.default_rng([seed, block, 1])
    which = np.resize(rng.permutation(n_shapes), n)
    rng.shuffle(which)
    return which


def deck_shapes(deck: Deck) -> list:
    """The shapes the particle blocks use, in block order, each once (a library's: all)."""
    out = []
    for block in deck.blocks:
        for shape in spec_shapes(deck.shapes[block.shape]):
            if shape not in out:
                out.append(shape)
    return out


def make_resolver(deck: Deck):
    """The resolver of the deck's ``[resolver]`` table.

    GeoDEM: a GeometricResolver on the first block's shape (others via ``for_pair``).
    NetDEM: ``NetworkResolver.load(model, strict)`` for the first block's shape;
    every shape of the deck must be the model's; a library model (``mldem train
    --shapes``): ``LibraryResolver``, which must hold every shape of the deck. InputError
    naming ``resolver.model``
    (or the option that set it, ``Deck.with_model``) when the model cannot be loaded
    or does not cover the shapes.
    """
    spec = deck.resolver
    shapes = deck_shapes(deck)
    if spec.type == "geo":
        from ..geometry import GeometricResolver

        return GeometricResolver(shapes[0])
    from ..ml.inference import NetworkResolver, resolve_model_path
    from ..ml.library import is_library

    where = deck.model_option or "resolver.model"
    try:
        model = str(spec.model)  # less its +refine / +exact-band suffixes, unless a folder
        base = model if Path(model).is_dir() else model.split("+")[0]
        if is_library(resolve_model_path(base)):
            return _library_resolver(spec, base != model, shapes)
        net = NetworkResolver.load(spec.model, strict=spec.strict, shape=shapes[0])
        for shape in shapes[1:]:
            net.for_pair(shape, shape)
    except InputError as exc:
        raise InputError(f"{where}: {exc}") from None
    return net


def _library_resolver(spec, suffixed: bool, shapes):
    """A LibraryResolver for the deck's shapes (every pair of them must be the library's);
    ``suffixed``: the model name carried +refine / +exact-band."""
    from ..ml.inference import resolve_model_path
    from ..ml.library import LibraryResolver

    if spec.strict or suffixed:
        raise InputError(
            "a library model has no trained ranges and no nets: strict and the +refine / "
            "+exact-band options do not apply to it"
        )
    lib = LibraryResolver.load(resolve_model_path(spec.model))
    for shape in shapes:
        lib.model.template(shape)
    return lib


def deck_signature(deck: Deck) -> str:
    """SHA-256 (hex) of the canonical JSON of the validated deck without ``run.duration``
    and ``[output]``: what a checkpoint of the deck's run must match to be resumed."""
    data = deck.model_dump(mode="json")
    data.pop("output", None)
    data.get("run", {}).pop("duration", None)
    contact = data.get("contact", {})
    kind = contact.pop("type", "linear")
    contact.pop("law", None)
    if kind == "linear":  # as before [contact] type: linear decks keep their signatures
        contact["law"] = "linear_spring"
    else:
        contact["type"] = kind
    text = json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()


def resume_simulation(deck: Deck, checkpoint: str | Path, warn=None):
    """Continue a run of ``deck`` from a checkpoint: ``(sim, run_kwargs)`` for the rest of it.

    The checkpoint's ``deck_signature`` (written by ``mldem run``) must be the deck's
    (:func:`deck_signature`); a checkpoint without one is accepted after
    ``warn(message)`` (default: warnings.warn). Wall events still ahead of the
    checkpoint's step are scheduled again (callbacks are not part of a checkpoint);
    run_kwargs cover the remaining duration.
    """
    from ..engine import Simulation
    from ..engine.checkpoint import read_meta

    meta = read_meta(Path(checkpoint))
    mine, theirs = deck_signature(deck), meta.get("deck_signature")
    if theirs is None:
        message = (
            f"checkpoint {str(checkpoint)!r} carries no deck signature (written before "
            "signatures); resuming without checking that it belongs to this deck"
        )
        (warn or warnings.warn)(message)
    elif theirs != mine:
        raise InputError(
            f"checkpoint {str(checkpoint)!r} belongs to another deck (signature "
            f"{theirs[:12]}, this deck's {mine[:12]})"
        )
    sim = Simulation.load_checkpoint(checkpoint, make_resolver(deck))
    if len(sim.walls) != len(deck.walls):
        raise InputError(
            f"checkpoint {str(checkpoint)!r} has {len(sim.walls)} walls, the deck has "
            f"{len(deck.walls)}: it belongs to another deck"
        )
    remaining = round(deck.run.duration / sim.dt) - sim.step_count
    if remaining <= 0:
        raise InputError(
            f"checkpoint {str(checkpoint)!r} is at t = {sim.time:.6g} s, at or after "
            f"run.duration = {deck.run.duration!r} s: nothing left to run"
        )
    schedule_wall_events(sim, deck)
    return sim, {"duration": remaining * sim.dt, "record_every": deck.run.record_every}


def _apply(sim, wall, event: WallEvent) -> None:
    if event.remove:
        sim.remove_wall(wall)
    else:
        sim.set_wall_motion(
            wall,
            velocity=event.velocity if event.velocity is not None else (0.0, 0.0),
            omega=event.omega if event.omega is not None else 0.0,
            center=event.center,
        )


def schedule_wall_events(sim, deck: Deck) -> None:
    """Schedule every wall's motion events still ahead of ``sim.step_count``.

    An event at time ``at`` acts after step round(at / dt) (from a one-shot callback);
    events at step 0 of a fresh simulation are applied at once. Wall w of the deck is
    wall index w of ``sim``.
    """
    for wall, spec in enumerate(deck.walls):
        for event in spec.motion:
            step = round(event.at / sim.dt)
            if step < sim.step_count or (step == sim.step_count and step > 0):
                continue  # already applied before the checkpoint
            if step == 0:
                _apply(sim, wall, event)
                continue

            def fire(sim_, wall=wall, event=event, step=step) -> None:
                if sim_.step_count == step:
                    _apply(sim_, wall, event)

            sim.add_callback(fire, every_steps=step)
