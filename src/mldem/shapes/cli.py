"""``mldem shapes from-image IMAGE --out DIR``: grain shape files from a photograph or a
micro-CT slice (:mod:`mldem.shapes.from_image`)."""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Annotated

import typer

from ..errors import InputError
from ..outputs import output_folder

#: files of an earlier from-image run in DIR (replaced only with --overwrite)
_OWN = ("grains.csv", "summary.json", "outlines.png")


def _threshold(text: str) -> str | float:
    try:
        return float(text)
    except ValueError:
        return text


def _earlier_outputs(out: Path) -> list[Path]:
    if not out.is_dir():
        return []
    own = [out / n for n in _OWN if (out / n).exists()]
    return own + sorted(p for p in out.glob("[0-9][0-9][0-9][0-9].json"))


def register(app: typer.Typer) -> None:
    """Add the ``shapes`` command group to ``app``."""
    group = typer.Typer(no_args_is_help=True, help="Grain shapes from images and outlines.")

    @group.command("from-image")
    def from_image(
        image: Annotated[
            str,
            typer.Argument(
                help="grey or colour image (PNG, TIFF, JPEG, ...), or skimage:NAME for a "
                "scikit-image sample (skimage:gravel)"
            ),
        ],
        out: Annotated[Path, typer.Option("--out", "-o", help="output folder (created)")],
        threshold: Annotated[
            str,
            typer.Option(
                help="otsu, li, yen, triangle, isodata, mean, minimum, local (adaptive, "
                "--block-size), or a grey level in [0, 1]"
            ),
        ] = "otsu",
        dark_grains: Annotated[
            bool, typer.Option("--dark-grains", help="grains darker than the background")
        ] = False,
        sigma: Annotated[
            float, typer.Option(help="Gaussian smoothing before the threshold, px")
        ] = 1.0,
        block_size: Annotated[int, typer.Option(help="block of --threshold local, px (odd)")] = 51,
        opening: Annotated[int, typer.Option(help="opening radius after the threshold, px")] = 1,
        split_depth: Annotated[
            float,
            typer.Option(
                help="touching grains are split where their distance-transform peaks rise "
                "this far above the saddle between them, px"
            ),
        ] = 1.0,
        min_area: Annotated[int, typer.Option(help="drop specks below this area, px")] = 30,
        fourier_tol: Annotated[
            float, typer.Option(help="largest radial error of a Fourier grain, px")
        ] = 0.75,
        polygon_tol: Annotated[float, typer.Option(help="polygon simplification, px")] = 0.3,
        max_vertices: Annotated[
            int, typer.Option(help="coarser simplification where a polygon has more vertices")
        ] = 80,
        shape_kind: Annotated[
            str, typer.Option(help="auto (Fourier where it fits, else polygon), fourier, polygon")
        ] = "auto",
        pixel_size: Annotated[
            float | None, typer.Option(help="m per pixel: physical sizes in grains.csv / JSON")
        ] = None,
        figure: Annotated[bool, typer.Option(help="write outlines.png")] = True,
        overwrite: Annotated[
            bool, typer.Option("--overwrite", help="replace an earlier from-image run in OUT")
        ] = False,
    ) -> None:
        """Segment IMAGE into grains; write OUT/<id>.json per grain, OUT/grains.csv,
        OUT/summary.json and OUT/outlines.png (outlines over the image)."""
        from .from_image import ImageOptions, grains_from_image, write_grains

        opts = ImageOptions(
            threshold=_threshold(threshold), dark_grains=dark_grains, sigma=sigma,
            split_depth=split_depth, block_size=block_size, opening=opening,
            min_area=min_area, fourier_tol=fourier_tol, polygon_tol=polygon_tol,
            max_vertices=max_vertices,
            pixel_size=pixel_size, shape_kind=shape_kind,
        )  # fmt: skip
        opts.check()
        earlier = _earlier_outputs(out)
        if earlier and not overwrite:
            raise InputError(
                f"--out {str(out)!r} already holds shape files ({earlier[0].name}, ...); "
                "pass --overwrite to replace them"
            )
        output_folder(out, "--out", create=False)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            gs = grains_from_image(image, opts)
        for w in caught:
            typer.echo(f"warning: {w.message}", err=True)
        output_folder(out, "--out")
        for p in earlier:
            p.unlink()
        write_grains(gs, out, figure=figure)
        kinds = [g.kind for g in gs.grains]
        typer.echo(
            f"{len(gs.grains)} grains ({kinds.count('fourier')} Fourier, "
            f"{kinds.count('polygon')} polygon; {gs.dropped_border} cut by the border, "
            f"{gs.dropped_small} specks, {len(gs.skipped)} skipped) written under {out}"
        )

    app.add_typer(group, name="shapes")
