"""Why a bed of rough Fourier grains does not come to rest (docs/experiments.md, Exp. 6).

``settle``: 120 grains in a 0.5 m x 1.5 m box, 3 s, the law of
examples/irregular_packing.toml (kn = kt = 1e7 N/m, friction 0.2, local
damping 0.7), GeoDEM, for grain-1, the same morphology without roughness,
and an ellipse of similar elongation. Reports the kinetic energy left and the
rate at which the energy balance grows over the last second (energy the
contact forces put in, J/m/s).

``sweep``: the cue slides around a fixed grain-1 object on circles at fixed
rotation (200,000 steps per circle); counts steps where overlap or contact
point jump by more than 100 step lengths and, at the first few, the number of
overlap regions before and after (shapely, 8192-vertex outlines).

Run: ``.venv/bin/python scripts/rough_contacts.py settle|sweep``; prints JSON.
"""

from __future__ import annotations

import json
import sys
import time
import tomllib
from pathlib import Path

import numpy as np

from mldem import FourierShape, GeometricResolver
from mldem.deck import build_simulation, parse_deck

ROOT = Path(__file__).resolve().parents[1]
VARIANTS = {
    "grain-1": {"type": "fourier", "template": "grain-1"},
    "grain-1 without roughness": {"type": "fourier", "elongation": 0.15, "irregularity": 0.06,
                                  "roughness": 0.0, "seed": 1, "n_harmonics": 32},
    "ellipse aspect 0.74": {"type": "ellipse", "aspect": 0.74},
}  # fmt: skip


def settle() -> list[dict]:
    rows = []
    for name, shape in VARIANTS.items():
        raw = tomllib.loads((ROOT / "examples/irregular_packing.toml").read_text())
        raw["run"].update(duration=3.0, record_every=0.05)
        raw["particles"][0].update(count=120, box=[0.0, 0.0, 0.5, 1.5])
        corners = [[0, 0], [0.5, 0], [0.5, 1.5], [0, 1.5]]
        raw["walls"] = [{"type": "segment", "p0": corners[i], "p1": corners[(i + 1) % 4]}
                        for i in range(4)]  # fmt: skip
        raw.pop("output", None)
        raw["shapes"]["grain"] = shape
        sim, _ = build_simulation(parse_deck(raw))
        t0 = time.perf_counter()
        rec = sim.run(3.0, record_every=0.05, progress=False)
        ke = rec.energy["kinetic"] + rec.energy["rotational"]
        late = rec.time >= 2.0
        rows.append(
            {
                "shape": name,
                "max_kinetic_J_per_m": float(ke.max()),
                "final_kinetic_J_per_m": float(ke[-1]),
                "balance_growth_2_to_3_s_J_per_m_per_s": float(
                    np.polyfit(rec.time[late], rec.energy_balance()[late], 1)[0]
                ),
                "wall_s": time.perf_counter() - t0,
            }
        )
    return rows


def sweep() -> dict:
    from shapely.geometry import Polygon as ShapelyPolygon

    shape = FourierShape.template("grain-1")
    geo = GeometricResolver(shape)
    outline = shape.boundary(8192)

    def region_count(pose) -> int:
        c, s = np.cos(pose[2]), np.sin(pose[2])
        other = ShapelyPolygon(outline @ np.array([[c, s], [-s, c]]) + pose[:2])
        inter = ShapelyPolygon(outline).intersection(other)
        return sum(g.area > 0 for g in getattr(inter, "geoms", [inter]))

    n = 200_000
    phi = np.linspace(0, 2 * np.pi, n, endpoint=False)
    circles, examples = [], []
    for r in (0.93, 0.96, 0.99):
        for theta in (0.3, 1.7, 4.0):
            cue = np.column_stack([r * np.cos(phi), r * np.sin(phi), np.full(n, theta)])
            c = geo.particle_particle(1.0, np.zeros(3), 1.0, cue)
            both = c.touching[1:] & c.touching[:-1]
            step = 2 * np.pi * r / n
            d_ov = np.where(both, np.abs(np.diff(c.overlap)), 0.0) / step
            d_pt = np.where(both, np.hypot(*np.diff(c.point, axis=0).T), 0.0) / step
            jumps = np.flatnonzero((d_ov > 100) | (d_pt > 100))
            circles.append({"r": r, "theta": theta, "touching_fraction": float(c.touching.mean()),
                            "median_d_overlap_per_step": float(np.median(d_ov[both])),
                            "jumps": len(jumps),
                            "largest_overlap_jump": float(d_ov.max() * step)})  # fmt: skip
            for k in jumps[: 2 if len(examples) < 6 else 0]:
                examples.append(
                    {
                        "r": r,
                        "theta": theta,
                        "overlap": [float(c.overlap[k]), float(c.overlap[k + 1])],
                        "regions": [region_count(cue[k]), region_count(cue[k + 1])],
                    }
                )
    return {"circles": circles, "examples": examples}


if __name__ == "__main__":
    what = sys.argv[1] if len(sys.argv) > 1 else "sweep"
    print(json.dumps(settle() if what == "settle" else sweep(), indent=1))
