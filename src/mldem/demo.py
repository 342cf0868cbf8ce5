"""`mldem demo`: a figure of exact contact geometry for a few particle pairs."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import numpy as np
import typer

from .geometry import GeometricResolver
from .shapes import Ellipse, FourierShape, Polygon, Shape


def outline(shape: Shape, size: float, pose, n: int = 400) -> np.ndarray:
    """World-coordinate boundary (n, 2) of a particle of ``size`` at ``pose`` = (x, y, angle)."""
    c, s = np.cos(pose[2]), np.sin(pose[2])
    pts = shape.boundary(n) * size
    return pts @ np.array([[c, s], [-s, c]]) + np.asarray(pose[:2])


def _line_hits(poly: np.ndarray, origin: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """Parameters s where origin + s * direction crosses the closed polygon ``poly``."""
    a, b = poly, np.roll(poly, -1, axis=0)
    e = b - a
    den = direction[0] * e[:, 1] - direction[1] * e[:, 0]
    w = a - origin
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (w[:, 0] * e[:, 1] - w[:, 1] * e[:, 0]) / den
        u = (w[:, 0] * direction[1] - w[:, 1] * direction[0]) / den
    ok = (u >= 0) & (u < 1) & np.isfinite(s)
    return s[ok]


def overlap_segment(poly1, poly2, point, normal) -> tuple[np.ndarray, np.ndarray] | None:
    """N1, N2 of Appendix A from dense outlines (for drawing only)."""
    from matplotlib.path import Path as MplPath

    ends = []
    for own, other in ((poly1, poly2), (poly2, poly1)):
        s = _line_hits(own, point, normal)
        inside = MplPath(other).contains_points(point + np.outer(s, normal))
        if not inside.any():
            return None
        s_in = s[inside]
        ends.append(point + s_in[np.argmin(np.abs(s_in))] * normal)
    return ends[0], ends[1]


def demo_cases() -> list[tuple[str, Shape, float, tuple, Shape | None, float, tuple]]:
    """(title, shape1, size1, pose1, shape2 or None for a wall, size2, pose2 or (alpha, d_o))."""
    ell = Ellipse(0.5)
    grain = FourierShape.template("grain-1")
    notch = Polygon([[0, 0], [3, 0], [3, 2], [2, 2], [1.5, 0.8], [1, 2], [0, 2]])
    return [
        ("ellipse - ellipse", ell, 1.0, (0.0, 0.0, 0.3), ell, 1.6, (1.05, 0.62, 2.0)),
        ("ellipse - wall", ell, 1.0, (0.0, 0.32, 0.5), None, 0.0, (0.1, 0.0)),
        ("grain-1 - grain-1", grain, 1.0, (0.0, 0.0, 0.0), grain, 1.4, (1.1, 0.3, 1.0)),
        (
            "polygon notch - ellipse (4 crossings)",
            notch,
            1.0,
            (0.0, 0.0, 0.0),
            ell,
            1.2,
            (0.0, 0.85, 1.5708),
        ),
        ("grain-1 - wall", grain, 1.0, (0.0, 0.28, 0.7), None, 0.0, (0.0, 0.0)),
        ("polygon - grain-1", notch, 1.3, (0.0, 0.0, 0.4), grain, 1.0, (0.75, 0.95, 0.0)),
    ]


def draw_contact_demo(out_dir: str | Path) -> Path:
    """Draw both outlines, contact point, normal and overlap segment for each demo case."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    cases = demo_cases()
    fig, axes = plt.subplots(2, 3, figsize=(12, 8))
    for ax, (title, s1, d1, p1, s2, d2, p2) in zip(axes.flat, cases, strict=True):
        poly1 = outline(s1, d1, p1)
        ax.fill(*poly1.T, alpha=0.35, color="tab:blue", label="particle 1")
        if s2 is None:
            alpha, d_o = p2
            c = GeometricResolver(s1).particle_wall(d1, p1, alpha, d_o)
            t = np.array([np.cos(alpha), np.sin(alpha)])
            foot = d_o * np.array([np.sin(alpha), -np.cos(alpha)])
            ax.plot(*np.array([foot - 1.5 * t, foot + 1.5 * t]).T, "k-", lw=2, label="wall")
            poly2 = None
        else:
            poly2 = outline(s2, d2, p2)
            ax.fill(*poly2.T, alpha=0.35, color="tab:orange", label="particle 2")
            c = GeometricResolver((s1, s2)).particle_particle(d1, p1, d2, p2)
        if c is not None:
            m, n = c.point, c.normal
            ax.plot(*m, "ko", ms=5, label="contact point M")
            ax.annotate("", xy=m + 0.4 * n, xytext=m, arrowprops=dict(arrowstyle="->", color="red"))
            seg = overlap_segment(poly1, poly2, m, n) if poly2 is not None else None
            if seg is None:
                seg = (m - 0.5 * c.overlap * n, m + 0.5 * c.overlap * n)
            ax.plot(*np.array(seg).T, "g-", lw=3, label="overlap segment")
            title += f"\noverlap = {c.overlap:.4f}"
        else:
            title += "\nno contact"
        ax.set_title(title, fontsize=10)
        ax.set_aspect("equal")
        ax.margins(0.1)
    axes.flat[0].legend(fontsize=7, loc="lower left")
    fig.suptitle(
        "mldem GeoDEM: contact point (black), normal toward particle 1 (red), overlap (green)"
    )
    fig.tight_layout()
    path = out / "contact_geometry.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def register(app) -> None:
    """Add the ``demo`` command to the mldem CLI."""

    @app.command()
    def demo(
        out: Annotated[Path, typer.Option(help="output folder")] = Path("results/demo"),
    ) -> None:
        """Draw exact contact geometry for six particle pairs (OUT/contact_geometry.png)."""
        path = draw_contact_demo(out)
        typer.echo(f"wrote {path}")
