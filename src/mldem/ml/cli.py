"""``mldem dataset | train | evaluate``: NetDEM commands, registered on the main typer app.

torch is imported inside ``train`` only, so the other commands run without it.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Annotated

import typer

from ..errors import InputError
from ..outputs import output_folder
from ..shapes import Ellipse, FourierShape, Shape, shape_from_descriptor


def parse_shape(text: str) -> Shape:
    """ "ellipse:<aspect>", a shipped grain template name ("grain-1"), or a descriptor JSON file."""
    if text.startswith("ellipse:"):
        try:
            aspect = float(text.split(":", 1)[1])
        except ValueError:
            raise InputError(f"--shape ellipse:<aspect> needs a number, got {text!r}") from None
        try:
            return Ellipse(aspect)
        except InputError as exc:
            raise InputError(f"--shape {text!r}: {exc}") from None
    p = Path(text)
    if p.suffix == ".json" or p.exists():
        return _shape_file(p)
    return FourierShape.template(text)


def _shape_file(p: Path) -> Shape:
    """The shape of a descriptor JSON file (Shape.descriptor); InputError naming the file."""
    where = f"--shape {str(p)!r}"
    if not p.is_file():
        raise InputError(f"{where}: no such file (or not a file)")
    try:
        desc = json.loads(p.read_text())
    except (OSError, ValueError, RecursionError) as exc:
        why = " ".join(str(exc).split())
        raise InputError(f"{where} is not a JSON shape descriptor ({why})") from None
    if not isinstance(desc, dict):
        raise InputError(f"{where}: a shape descriptor is a JSON object, got {type(desc).__name__}")
    try:
        return shape_from_descriptor(desc)
    except (KeyError, TypeError, ValueError) as exc:
        if isinstance(exc, InputError):
            raise InputError(f"{where}: {exc}") from None
        raise InputError(f"{where}: bad shape descriptor ({type(exc).__name__}: {exc})") from None


def out_folder(path: Path, option: str = "--out", create: bool = False) -> Path:
    """``path`` checked (before any work) to be a folder or creatable as one, and created
    if ``create``; InputError naming ``option`` otherwise (mldem.outputs.output_folder)."""
    return output_folder(path, option, create)


def _sizes(text: str, option: str) -> list[int]:
    try:
        return [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise InputError(f"{option} must be comma-separated integers, got {text!r}") from None


def register(app: typer.Typer) -> None:
    """Add the dataset, train and evaluate commands to ``app``."""

    @app.command()
    def dataset(
        shape: Annotated[str, typer.Option(help='"ellipse:0.5", "grain-1" or a descriptor .json')],
        out: Annotated[Path, typer.Option(help="output directory (dataset.npz + dataset.json)")],
        pp: Annotated[
            int, typer.Option(help="particle-particle samples (half train, half test)")
        ] = 400_000,
        pw: Annotated[
            int, typer.Option(help="particle-wall samples (half train, half test)")
        ] = 100_000,
        r_max: Annotated[float, typer.Option(help="largest cue/object size ratio")] = 2.0,
        seed: Annotated[int, typer.Option(help="random seed")] = 0,
        workers: Annotated[
            int | None,
            typer.Option(help="label in chunks on a LocalCluster of N worker processes"),
        ] = None,
        scheduler: Annotated[
            str | None, typer.Option(help="label in chunks on the Dask cluster at this address")
        ] = None,
    ) -> None:
        """Draw and label training/testing samples (paper Section 3.3); with --workers or
        --scheduler the labelling runs in chunks on Dask (the same dataset bit for bit)."""
        from ..cluster import check_options, open_client
        from .sampling import SamplingConfig, make_dataset

        t0 = time.perf_counter()
        check_options(workers, scheduler)
        sh = parse_shape(shape)
        config = SamplingConfig(pp, pw, r_max, seed)
        config.validate()
        out_folder(out)
        with open_client(workers, scheduler) as client:
            ds = make_dataset(sh, config, progress=True, client=client)
        ds.save(out)
        typer.echo(f"wrote {out} in {time.perf_counter() - t0:.1f} s")

    @app.command()
    def train(
        out: Annotated[
            Path, typer.Option(help="model directory to write (e.g. models/ellipse-0.5)")
        ],
        shape: Annotated[
            str | None, typer.Option(help='"ellipse:0.5", "grain-1" or a descriptor .json')
        ] = None,
        shapes: Annotated[
            Path | None,
            typer.Option(
                help="a folder of shape files (e.g. mldem shapes from-image's): a library "
                "model for all of them, support tables per template, no nets and no data "
                "(models/README.md, 'Many shapes'); instead of --shape"
            ),
        ] = None,
        glob: Annotated[str, typer.Option(help="with --shapes: which files")] = "*.json",
        data: Annotated[
            Path | None, typer.Option(help="existing dataset directory to reuse")
        ] = None,
        pp: Annotated[int, typer.Option(help="particle-particle samples")] = 400_000,
        pw: Annotated[int, typer.Option(help="particle-wall samples")] = 100_000,
        r_max: Annotated[float, typer.Option(help="largest cue/object size ratio")] = 2.0,
        seed: Annotated[int, typer.Option(help="random seed (data and training)")] = 0,
        optimizer: Annotated[str, typer.Option(help="lm, adam or lbfgs")] = "lm",
        hidden: Annotated[str, typer.Option(help="hidden layer widths")] = "15,15,15",
        classifier_hidden: Annotated[
            str, typer.Option(help="hidden layer widths of the status nets (default: --hidden)")
        ] = "",
        shared_regressor: Annotated[
            bool, typer.Option(help="one multi-output regressor per kind")
        ] = False,
        max_epochs: Annotated[int, typer.Option(help="epoch cap per net")] = 5000,
        max_fail: Annotated[int, typer.Option(help="validation failures before stopping")] = 10,
        mu: Annotated[
            float, typer.Option(help="initial LM damping (a resume starts at max(mu, last mu))")
        ] = 1e-3,
        time_limit: Annotated[
            float | None, typer.Option(help="seconds per net (stop early)")
        ] = None,
        max_train: Annotated[int | None, typer.Option(help="cap on training rows per net")] = None,
        classifier_optimizer: Annotated[
            str | None, typer.Option(help="optimizer of the status nets (default: --optimizer)")
        ] = None,
        classifier_loss: Annotated[
            str, typer.Option(help="mse (softmax MSE, as patternnet+trainlm) or ce (cross-entropy)")
        ] = "mse",
        max_train_classifier: Annotated[
            int | None, typer.Option(help="cap on training rows of the status nets")
        ] = None,
        centre_line: Annotated[
            bool,
            typer.Option(
                help="pp centre-line gap inputs; the gaps decide touching / apart where they "
                "can (star-shaped templates; models/README.md)"
            ),
        ] = False,
        hull_rule: Annotated[
            bool,
            typer.Option(
                help="with --centre-line: pairs with disjoint convex hulls are apart, and for a "
                "convex template pairs with overlapping hulls touch (models/README.md)"
            ),
        ] = False,
        pw_method: Annotated[
            str,
            typer.Option(
                help="nets (the paper's) or support-table: walls from the template's support "
                "table, exact up to interpolation, no pw nets (models/README.md)"
            ),
        ] = "nets",
        pp_method: Annotated[
            str,
            typer.Option(
                help="nets (the paper's); support-table: pairs of a smooth template (an "
                "ellipse or a Fourier grain) from its hull's support function, exact status, "
                "no nets and no data (pairs near a grain's pockets go to exact geometry); or "
                "tangency-table: pairs of a Fourier grain at equal sizes from a certified "
                "table of its tangency distance (about 1.5 minutes to build; the rest go to "
                "exact geometry); both need --pw-method support-table (models/README.md)"
            ),
        ] = "nets",
        only: Annotated[
            str,
            typer.Option(help="retrain only these nets (e.g. pp/status,pw/status), keep the rest"),
        ] = "",
        resume: Annotated[
            bool, typer.Option(help="with --only: continue from the nets' current weights")
        ] = False,
        threads: Annotated[int | None, typer.Option(help="torch threads")] = None,
        results: Annotated[Path | None, typer.Option(help="default results/models/<name>")] = None,
        evaluate: Annotated[bool, typer.Option(help="evaluate and draw figures afterwards")] = True,
    ) -> None:
        """Generate data, train the nets and evaluate them, end to end (--shape); or build a
        library model of a folder's shapes, no data or training (--shapes)."""
        from .evaluate import evaluate_model
        from .sampling import Dataset, SamplingConfig, make_dataset
        from .train import TrainConfig, train_model

        t0 = time.perf_counter()
        if (shape is None) == (shapes is None):
            raise InputError("mldem train needs one of --shape or --shapes")
        out_folder(out)
        if shapes is not None:
            _library_model(shapes, glob, out, t0)
            return
        sh = parse_shape(shape)
        if pp_method != "nets":
            _support_model(shape, sh, out, pp_method, pw_method, t0)
            return
        res_dir = out_folder(results or Path("results/models") / out.name, "--results", True)
        if data is not None:
            ds = Dataset.load(data)
        else:
            ds = make_dataset(sh, SamplingConfig(pp, pw, r_max, seed), progress=True)
            ds.save(res_dir / "dataset")
        if ds.shape != sh:
            raise InputError(f"dataset is for {ds.shape!r}, --shape says {sh!r}")
        t_data = time.perf_counter() - t0
        cfg = TrainConfig(
            optimizer=optimizer,
            hidden=tuple(_sizes(hidden, "--hidden")),
            classifier_hidden=tuple(_sizes(classifier_hidden, "--classifier-hidden"))
            if classifier_hidden
            else None,
            shared_regressor=shared_regressor,
            max_epochs=max_epochs,
            max_fail=max_fail,
            mu=mu,
            time_limit_s=time_limit,
            max_train=max_train,
            classifier_optimizer=classifier_optimizer,
            classifier_loss=classifier_loss,
            max_train_classifier=max_train_classifier,
            centre_line=centre_line,
            hull_rule=hull_rule,
            pw_method=pw_method.replace("-", "_"),
            seed=seed,
            threads=threads,
        )
        only_nets = {v.strip() for v in only.split(",") if v.strip()} or None
        train_model(
            ds,
            cfg,
            out,
            log_path=res_dir / "training_log.jsonl",
            name=out.name,
            only=only_nets,
            resume=resume,
        )
        t_train = time.perf_counter() - t0 - t_data
        if evaluate:
            m = evaluate_model(out, res_dir, data=res_dir / "dataset" if data is None else data)
            for kind in ("pw", "pp"):
                te = m[kind]["test"]
                typer.echo(
                    f"{kind} test: status {te['status_accuracy_percent']:.3f} %, MAE "
                    + ", ".join(f"{k} {v:.2e}" for k, v in te["mae"].items() if v is not None)
                )
        typer.echo(
            f"data {t_data:.1f} s, training {t_train:.1f} s, "
            f"total wall time {time.perf_counter() - t0:.1f} s"
        )

    def _support_model(
        shape: str, sh: Shape, out: Path, pp_method: str, pw_method: str, t0: float
    ) -> None:
        """``mldem train --pp-method support-table`` or ``tangency-table``: a model without
        nets; the manifest records the command that rebuilds it."""
        from . import tangency_table
        from .export import save_support_model, save_tangency_model

        if pp_method not in ("support-table", "tangency-table") or pw_method != "support-table":
            raise InputError(
                f"--pp-method must be nets, support-table or tangency-table, got {pp_method!r}; "
                "the tables need --pw-method support-table"
            )
        command = (
            f"mldem train --shape {shape} --out {out} "
            f"--pp-method {pp_method} --pw-method support-table"
        )
        training = {"method": pp_method.replace("-", "_"), "command": command}
        if pp_method == "tangency-table":
            table = tangency_table.build(sh, progress=typer.echo)
            training["seconds"] = time.perf_counter() - t0
            save_tangency_model(out, sh, out.name, training, table)
            what = f"tangency table, {table.safe_fraction:.1%} of its cells certified"
        else:
            training["seconds"] = time.perf_counter() - t0
            save_support_model(out, sh, out.name, training)
            what = "support tables"
        typer.echo(f"wrote {out} ({what}, no nets) in {time.perf_counter() - t0:.1f} s")

    def _library_model(folder: Path, glob: str, out: Path, t0: float) -> None:
        """``mldem train --shapes DIR``: a library model of the folder's shapes."""
        from .library import build_library, folder_shapes

        found = folder_shapes(folder, glob)
        command = f"mldem train --shapes {folder} --glob {glob!r} --out {out}"
        typer.echo(f"{len(found)} shapes in {folder}")

        def progress(i: int, n: int) -> None:
            typer.echo(f"  tables {i}/{n} ({time.perf_counter() - t0:.1f} s)")

        build_library(found, out, out.name, command, progress=progress)
        size = sum(f.stat().st_size for f in out.iterdir()) / 1e6
        typer.echo(f"wrote {out} ({len(found)} shapes, {size:.1f} MB) in "
                   f"{time.perf_counter() - t0:.1f} s")  # fmt: skip

    @app.command()
    def evaluate(
        model: Annotated[str, typer.Argument(help="model directory or shipped model name")],
        data: Annotated[
            Path | None, typer.Option(help="dataset directory (default: regenerate)")
        ] = None,
        out: Annotated[Path | None, typer.Option(help="default results/models/<name>")] = None,
        figures: Annotated[bool, typer.Option(help="draw Figs. 9-12 and 32")] = True,
        size_study: Annotated[
            str, typer.Option(help="Fig. 9 training sizes, e.g. 1000,5000,20000")
        ] = "",
        size_epochs: Annotated[int, typer.Option(help="epoch cap of the Fig. 9 classifiers")] = 200,
    ) -> None:
        """Accuracy, MAE and figures of a trained model, in results/models/<name>/."""
        from .evaluate import evaluate_model
        from .inference import resolve_model_path

        path = resolve_model_path(model)
        res_dir = out_folder(out or Path("results/models") / path.name)
        if data is None and (res_dir / "dataset").exists():
            data = res_dir / "dataset"
        m = evaluate_model(
            path, res_dir, data, figures, _sizes(size_study, "--size-study") or None, size_epochs
        )
        typer.echo(json.dumps({k: m[k] for k in ("pp", "pw")}, indent=1))
        typer.echo(f"wrote {res_dir / 'metrics.json'}")
