"""The ``legdet`` command: parses arguments, calls the library, shows progress and results."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from legdet.cli.autolabel import autolabel
from legdet.cli.batch import OutDirOption, SchedulerOption, WorkersOption, output_mode, run_many
from legdet.cli.calibrate import calibrate_app
from legdet.cli.detect import bench_detect_command, detect
from legdet.cli.extras import missing_extra
from legdet.cli.options import (
    REPLACED_FILE,
    REPLACED_FOLDER,
    ConfigOption,
    SourceArgument,
    SourcesArgument,
    TopicOption,
    console,
    print_error,
    progress_bar,
    source_kind,
)
from legdet.cli.plot import plot_app
from legdet.cli.track import evaluate_people, track
from legdet.errors import ConfigError, DataFileError, FeatureError, LegdetError, one_line

if TYPE_CHECKING:
    from collections.abc import Mapping

    from legdet.config import Config
    from legdet.features.table import FeatureTable

__all__ = ["app", "main"]

app = typer.Typer(
    name="legdet",
    help="Find people in 2D laser range finder scans.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    # Plain help text: typer's rich formatting imports a tenth of a second (or more) of modules
    # before the first line of help, which `legdet --help` should print at once.
    rich_markup_mode=None,
)


def _print_version(value: bool) -> None:
    if value:
        from legdet.version import legdet_version

        print(f"legdet {legdet_version()}")
        raise typer.Exit


@app.callback()
def _root(
    version: Annotated[
        bool,
        typer.Option(
            "--version", callback=_print_version, is_eager=True, help="Print the version and exit."
        ),
    ] = False,
) -> None:
    """Find people in 2D laser range finder scans."""


REAL_FOLDER = Path("..") / "shared" / "data" / "leg_tracker"
"""Where the real leg_tracker recordings lie, from the project's root."""

bench_app = typer.Typer(help="Speed and quality benchmarks (never part of the tests).")
app.add_typer(bench_app, name="bench")
app.add_typer(plot_app, name="plot")
app.add_typer(calibrate_app, name="calibrate")
app.command("detect")(detect)
bench_app.command("detect")(bench_detect_command)
app.command("track")(track)
app.command("evaluate-people")(evaluate_people)
app.command("autolabel")(autolabel)


def _config(
    path: Path | None,
    *,
    method: str | None = None,
    jump_distance: float | None = None,
    max_gap: int | None = None,
    min_points: int | None = None,
    feature_set_name: str | None = None,
) -> Config:
    from legdet.config import load_config
    from legdet.features.registry import feature_set

    config = load_config(path)
    config = config.with_overrides(
        "segment",
        method=method,
        jump_distance_m=jump_distance,
        max_gap_beams=max_gap,
        min_points=min_points,
    )
    config = config.with_overrides("features", feature_set=feature_set_name)
    try:
        feature_set(config.features.feature_set)
    except FeatureError as err:
        where = "--features" if feature_set_name is not None else f"{path}: [features] feature_set"
        msg = f"{where}: {err}"
        raise ConfigError(msg) from err
    return config


@app.command()
def sensors() -> None:
    """List the sensor presets."""
    import numpy as np
    from rich.table import Table

    from legdet.sensors.laser import SENSORS

    table = Table("name", "beams", "first..last beam (deg)", "step (deg)", "range (m)", "noise (m)")
    for spec in SENSORS.values():
        first = np.degrees(spec.angle_min)
        last = np.degrees(spec.angle_min + (spec.n_beams - 1) * spec.angle_increment)
        table.add_row(
            spec.name,
            str(spec.n_beams),
            f"{first:.1f}..{last:.1f}",
            f"{np.degrees(spec.angle_increment):.3f}",
            f"{spec.range_min:g}-{spec.range_max:g}",
            f"{spec.range_noise_m:g}",
        )
    console().print(table)
    for spec in SENSORS.values():
        console().print(f"[bold]{spec.name}[/bold]: {spec.description}")


@app.command()
def info(
    source: SourceArgument,
    topic: TopicOption = None,
    config_path: ConfigOption = None,
) -> None:
    """Describe the scans of a recording: count, beams, field of view, no-return beams."""
    import numpy as np

    from legdet.config import load_config
    from legdet.io import open_scans, scan_topics

    cloud = load_config(config_path).pointcloud
    if source_kind(source) == "bag" and topic is None:
        topics = scan_topics(source)
        console().print(f"scan topics: {', '.join(topics) or 'none'}")
        if len(topics) != 1:
            return
    count = 0
    returns = 0
    first = None
    for scan in open_scans(source, topic, cloud):
        first = first or scan
        count += 1
        returns += int(scan.is_return.sum())
    if first is None:
        console().print("no scans")
        return
    console().print(
        f"{count} scans, {first.n_beams} beams, fov {np.degrees(first.fov):.1f} deg, "
        f"step {np.degrees(first.angle_increment):.4f} deg, range {first.range_min:g}-"
        f"{first.range_max:g} m, frame {first.frame_id!r}, "
        f"{100.0 * returns / (count * first.n_beams):.1f}% beams with a return"
    )


@app.command()
def segment(
    source: SourceArgument,
    topic: TopicOption = None,
    config_path: ConfigOption = None,
    method: Annotated[str | None, typer.Option(help="jump or adaptive.")] = None,
    jump_distance: Annotated[float | None, typer.Option(help="Jump distance (m).")] = None,
    max_gap: Annotated[int | None, typer.Option(help="Bridgeable no-return beams.")] = None,
    min_points: Annotated[int | None, typer.Option(help="Smallest segment (points).")] = None,
) -> None:
    """Segment every scan of a recording and summarise the segments found."""
    import numpy as np

    from legdet.io import open_scans
    from legdet.segment.segmenter import segment_scan

    config = _config(
        config_path,
        method=method,
        jump_distance=jump_distance,
        max_gap=max_gap,
        min_points=min_points,
    )
    per_scan = []
    sizes = []
    limit = config.segment.range_max_m
    unlimited = config.segment.model_copy(update={"range_max_m": None})
    dropped, scanner_ranges = 0, set()
    for scan in open_scans(source, topic, config.pointcloud):
        segs = segment_scan(scan, config.segment)
        per_scan.append(segs.n_segments)
        sizes.append(segs.sizes)
        scanner_ranges.add(scan.range_max)
        if limit is not None and limit < scan.range_max:
            dropped += segment_scan(scan, unlimited).n_segments - segs.n_segments
    if not per_scan:
        console().print("no scans")
        return
    all_sizes = np.concatenate(sizes)
    if not all_sizes.size:
        msg = (
            f"{source}: {len(per_scan)} scans but no segments (no beam with a return, or every "
            f"segment shorter than min_points {config.segment.min_points}); nothing to summarise"
        )
        raise DataFileError(msg)
    console().print(
        f"{len(per_scan)} scans, {all_sizes.size} segments "
        f"({np.mean(per_scan):.1f} per scan, {min(per_scan)}-{max(per_scan)}); points per "
        f"segment: median {np.median(all_sizes):.0f}, max {all_sizes.max()}"
    )
    scanner = "..".join(f"{r:g}" for r in sorted({min(scanner_ranges), max(scanner_ranges)}))
    console().print(
        f"range limit: segment.range_max_m = {limit:g} m (the scanner's range_max: {scanner} m); "
        f"{dropped} segments beyond it dropped"
        if limit is not None
        else f"range limit: the scanner's range_max ({scanner} m); no segment dropped for range"
    )


@app.command()
def extract(
    sources: SourcesArgument,
    out: Annotated[
        Path | None,
        typer.Option("--out", help="Output Parquet feature table (one input). " + REPLACED_FILE),
    ] = None,
    out_dir: OutDirOption = None,
    topic: TopicOption = None,
    config_path: ConfigOption = None,
    features: Annotated[str | None, typer.Option(help="Feature set: paper or leigh.")] = None,
    scheduler: SchedulerOption = None,
    workers: WorkersOption = None,
) -> None:
    """Segment recordings and write the features of every segment (labels unknown)."""
    from legdet.cli.jobs import ExtractJob, extract_recording
    from legdet.io.outputs import claim_output
    from legdet.io.sources import scan_count

    if output_mode("extract", sources, out, out_dir) == "many":
        config = _config(config_path, feature_set_name=features)
        run_many(
            ExtractJob(topic, config),
            sources,
            Path(str(out_dir)),
            suffix=".parquet",
            inputs=[config_path],
            scheduler=scheduler,
            workers=workers,
        )
        return
    source, out = sources[0], Path(str(out))
    with claim_output(out, [source, config_path], suffixes=(".parquet",)):
        config = _config(config_path, feature_set_name=features)
        with progress_bar("extract") as progress:
            task = progress.add_task("scans", total=scan_count(source, topic))
            result = extract_recording(
                source, out, topic, config, lambda done: progress.update(task, completed=done)
            )
    console().print(
        f"{result.n_rows} segments x {len(result.columns)} features ({result.feature_set}) -> {out}"
    )


@app.command()
def label(
    sources: Annotated[list[Path], typer.Argument(help="Bags to label.")],
    out: Annotated[
        Path | None,
        typer.Option(
            "--out", help="Output Parquet feature table (all the bags in one). " + REPLACED_FILE
        ),
    ] = None,
    out_dir: OutDirOption = None,
    topic: Annotated[
        str | None, typer.Option("--topic", help="LaserScan topic (default: the only one).")
    ] = None,
    positions: Annotated[
        str | None,
        typer.Option(help="Topic of labelled leg positions (PoseArray); segments there are legs."),
    ] = None,
    negative: Annotated[
        bool, typer.Option("--negative", help="Nobody is in these bags: every segment is 0.")
    ] = False,
    background: Annotated[
        bool,
        typer.Option(
            "--background",
            help="A standing scanner: static background 0, legs of people walking past 1, "
            "the rest unknown (settings: [background] of --config).",
        ),
    ] = False,
    radius: Annotated[float, typer.Option(help="Position match radius (m).")] = 0.1,
    config_path: ConfigOption = None,
    features: Annotated[str | None, typer.Option(help="Feature set.")] = None,
    scheduler: SchedulerOption = None,
    workers: WorkersOption = None,
) -> None:
    """Make labelled feature tables from bags: legs at positions, negatives, or a background.

    --out writes one table of all the bags; --out-dir one table per bag, in parallel.
    """
    from legdet.cli.jobs import LabelJob, LabelMode, label_recording, labels_summary
    from legdet.features.table import FeatureTable
    from legdet.io.outputs import claim_output
    from legdet.io.tables import write_feature_table

    choices: tuple[tuple[str, LabelMode, bool], ...] = (
        ("--positions", "positions", positions is not None),
        ("--negative", "negative", negative),
        ("--background", "background", background),
    )
    modes = [(name, mode) for name, mode, given in choices if given]
    if len(modes) != 1:
        msg = (
            "label: give exactly one of --positions TOPIC (legs at those positions), --negative "
            "(no legs) or --background (a standing scanner's background); got "
            f"{' and '.join(name for name, _ in modes) if modes else 'none'}"
        )
        raise ConfigError(msg)
    mode = modes[0][1]
    if out_dir is not None or out is None:
        output_mode("label", sources, out, out_dir)  # refuses neither and both
        config = _config(config_path, feature_set_name=features)
        run_many(
            LabelJob(mode, topic, positions, radius, config),
            sources,
            Path(str(out_dir)),
            suffix=".parquet",
            inputs=[config_path],
            scheduler=scheduler,
            workers=workers,
        )
        return
    with claim_output(out, [*sources, config_path], suffixes=(".parquet",)):
        config = _config(config_path, feature_set_name=features)
        tables = []
        with progress_bar("label") as progress:
            task = progress.add_task("recordings", total=len(sources))
            for bag in sources:
                tables.append(label_recording(bag, mode, topic, positions, radius, config))
                progress.advance(task)
        table = FeatureTable.concatenate(tables)
        write_feature_table(table, out)
    console().print(f"{labels_summary(table)} -> {out}")


@app.command("feature-sets")
def list_feature_sets(
    name: Annotated[str | None, typer.Argument(help="Show only this set.")] = None,
    markdown: Annotated[
        bool, typer.Option("--markdown", help="Print the docs page (docs/features.md).")
    ] = False,
) -> None:
    """List the feature sets and the definition of every feature."""
    from rich.table import Table

    from legdet.features.registry import feature_set, feature_sets, features_markdown

    sets = [feature_set(name)] if name else list(feature_sets().values())
    if markdown:
        print(features_markdown([feature_set(name)] if name else None), end="")
        return
    for fs in sets:
        table = Table(
            "column", "unit", "definition", title=f"{fs.name} v{fs.version}: {fs.description}"
        )
        for f in fs.features:
            table.add_row(f.name, f.unit, f.definition)
        console().print(table)


@app.command()
def simulate(
    out: Annotated[
        Path,
        typer.Option("--out", help="Output folder: one recording per scenario. " + REPLACED_FOLDER),
    ],
    scenario: Annotated[
        str,
        typer.Option(help="single, group, objects, random, or all (the paper's three + random)."),
    ] = "all",
    scans: Annotated[
        int | None, typer.Option(help="Scans per scenario (default: the paper-sized default).")
    ] = None,
    seed: Annotated[int, typer.Option(help="Seed of every random choice.")] = 0,
    sensor_name: Annotated[str, typer.Option("--sensor", help="Sensor preset.")] = "sick_lms200",
    bag: Annotated[
        bool, typer.Option("--bag", help="Also write a ROS 2 bag per scenario.")
    ] = False,
    camera: Annotated[
        bool,
        typer.Option(
            "--camera",
            help="Bag with camera images and true keypoints, and <scenario>_calibration.json "
            "beside it (implies --bag): a recording for legdet autolabel.",
        ),
    ] = False,
    frame_drop: Annotated[
        float, typer.Option(help="With --camera: share of images left out (seeded).")
    ] = 0.0,
    scans_as: Annotated[
        str,
        typer.Option(
            "--scans-as",
            help="With --camera: laserscan (a bag's /scan), pointcloud2 (a bag's /cloud) or ply "
            "(<scenario>_frames/: numbered .ply clouds and images, no stamps).",
        ),
    ] = "laserscan",
    config_path: ConfigOption = None,
) -> None:
    """Simulate scenarios and write their scans and ground truth (Parquet; optionally a bag)."""
    import numpy as np
    from rich.table import Table

    from legdet.autolabel.calibfile import write_calibration
    from legdet.config import load_config
    from legdet.io.outputs import claim_output
    from legdet.sim.camera import sim_calibration
    from legdet.sim.export import (
        check_frame_drop,
        write_recording_bag,
        write_recording_folder,
    )
    from legdet.sim.labels import labelled_features
    from legdet.sim.recording import write_recording
    from legdet.sim.scenarios import SCENARIOS, make_scenario
    from legdet.sim.simulate import simulate as run

    config = load_config(config_path)
    check_frame_drop(frame_drop)
    if scans_as not in ("laserscan", "pointcloud2", "ply"):
        msg = f"--scans-as {scans_as!r}; expected laserscan, pointcloud2 or ply"
        raise ConfigError(msg)
    names = list(SCENARIOS) if scenario == "all" else [scenario]
    specs = [make_scenario(name, seed, scans, sensor_name) for name in names]  # checked first
    with claim_output(out, [config_path], kind="folder"):
        table = Table(
            "scenario", "scans", "people", "segments", "legs (1)", "not legs (0)", "ambiguous"
        )
        for name, spec in zip(names, specs, strict=True):
            with console().status(f"simulating {name}: {spec.n_scans} scans"):
                recording = run(spec, config.sim)
                write_recording(recording, out / name)
                calibration = sim_calibration() if camera else None
                if calibration is not None and scans_as == "ply":
                    write_recording_folder(
                        recording,
                        out / f"{name}_frames",
                        calibration,
                        frame_drop=frame_drop,
                        seed=seed,
                    )
                elif bag or camera:
                    write_recording_bag(
                        recording,
                        out / f"{name}_bag",
                        camera=calibration,
                        frame_drop=frame_drop,
                        seed=seed,
                        scans_as="pointcloud2" if scans_as == "pointcloud2" else "laserscan",
                    )
                if calibration is not None:
                    write_calibration(
                        calibration,
                        out / f"{name}_calibration.json",
                        comment="legdet simulator camera",
                    )
                labels = labelled_features(recording, config).label
            table.add_row(
                name,
                str(recording.n_scans),
                str(spec.crowd.n_people),
                str(labels.size),
                str(int(np.sum(labels == 1))),
                str(int(np.sum(labels == 0))),
                str(int(np.sum(labels == -1))),
            )
        console().print(table)
        console().print(
            f"recordings -> {out}/<scenario>"
            + (
                " and <scenario>_frames"
                if camera and scans_as == "ply"
                else (" and <scenario>_bag" if bag or camera else "")
            )
            + (" with <scenario>_calibration.json" if camera else "")
        )


@app.command()
def reproduce(
    out: Annotated[Path, typer.Option("--out", help="Output folder. " + REPLACED_FOLDER)] = Path(
        "out/reproduce"
    ),
    scale: Annotated[
        float, typer.Option(help="Fraction of the paper-sized data set (scans per scenario).")
    ] = 1.0,
    seed: Annotated[int, typer.Option(help="Seed of every random choice.")] = 0,
    quick: Annotated[
        bool, typer.Option("--quick", help="Tiny grids, four models, a tenth of the data.")
    ] = False,
    real: Annotated[
        Path | None,
        typer.Option(help="leg_tracker folder (default: ../shared/data/leg_tracker if present)."),
    ] = None,
    config_path: ConfigOption = None,
) -> None:
    """Run the paper's pipeline on the built-in simulator and write DIR/report.md."""
    from legdet.config import load_config
    from legdet.experiments.reproduce import reproduce as run_reproduce

    if real is None:
        default = Path("..") / "shared" / "data" / "leg_tracker"
        real = default if default.is_dir() else None
    if quick and scale == 1.0:
        scale = 0.1
    with console().status("reproduce") as status:
        result = run_reproduce(
            out,
            scale=scale,
            seed=seed,
            config=load_config(config_path),
            quick=quick,
            real=real,
            progress=status.update,
        )
    counts = result.counts
    console().print(
        f"{counts['scans']} scans: {counts['segments']} segments, {counts['legs']} legs, "
        f"{counts['not_legs']} not legs, {counts['ambiguous']} ambiguous"
    )
    console().print(f"report -> {result.report}; figures -> {result.metrics}")


@app.command()
def train(
    features: Annotated[
        list[Path],
        typer.Argument(
            help="Labelled feature tables (.parquet), concatenated; e.g. legs and negatives."
        ),
    ],
    out: Annotated[Path, typer.Option("--out", help="Output folder. " + REPLACED_FOLDER)],
    models: Annotated[
        str, typer.Option(help="Comma-separated model names, or 'paper' for Table 1's seven.")
    ] = "xgboost",
    quick: Annotated[bool, typer.Option("--quick", help="Tiny grids.")] = False,
    seed: Annotated[int, typer.Option(help="Seed of every random choice.")] = 0,
    held_out: Annotated[
        bool,
        typer.Option(
            "--held-out/--no-held-out",
            help="Also score each model on whole recordings (or blocks of scans of one) it never "
            "saw, on the natural class distribution: what a robot sees (one more grid search).",
        ),
    ] = True,
    natural: Annotated[
        bool,
        typer.Option(
            "--natural",
            help="Fit on the natural class distribution (every labelled row of the training "
            "side, legs a minority as on a robot), the training side split first by recording; "
            "the saved model's threshold is the best F1 of 5-fold out-of-fold predictions of its "
            "training rows. Instead of the paper's balanced rows and 0.5; slower.",
        ),
    ] = False,
    config_path: ConfigOption = None,
) -> None:
    """Grid-search, evaluate and save models trained on labelled feature tables.

    Several tables (of one feature set and the same columns) are concatenated, in order.
    """
    from legdet.config import load_config
    from legdet.experiments.protocols import held_out as held_out_scores
    from legdet.experiments.protocols import paper_table
    from legdet.experiments.report import (
        HELD_OUT_CAPTION,
        model_results_data,
        table1_markdown,
        transfer_data,
        transfer_markdown,
    )
    from legdet.io.outputs import claim_output
    from legdet.io.tables import read_feature_tables
    from legdet.learn.export import manifest_for, save_model
    from legdet.learn.models import PAPER_MODELS, model_spec

    with claim_output(out, [*features, config_path], kind="folder"):
        table = read_feature_tables(features)
        names = list(PAPER_MODELS) if models == "paper" else [m.strip() for m in models.split(",")]
        for name in names:
            model_spec(name)
        config = load_config(config_path)
        if natural:
            _train_natural(table, names, features, out, config, quick=quick, seed=seed)
            return
        with console().status("training") as status:
            try:
                results, split = paper_table(
                    table, names, quick=quick, seed=seed, progress=status.update
                )
                scored = {
                    name: held_out_scores(
                        table, name, quick=quick, seed=seed, progress=status.update
                    )
                    for name in (names if held_out else [])
                }
            except FeatureError as err:  # the tables do not fit the protocol: name them
                msg = f"{', '.join(str(p) for p in features)}: {err}"
                raise FeatureError(msg) from err
        (out / "models").mkdir(parents=True, exist_ok=True)
        for name, r in results.items():
            manifest = manifest_for(r.fit, table, config, split, r.metrics, seed)
            path = save_model(r.fit.estimator, manifest, out / "models" / f"{name}.legdet.onnx")
            beside = (
                f", {scored[name].natural.f1:.3f} {scored[name].title}, natural distribution"
                if name in scored
                else ""
            )
            console().print(
                f"{r.fit.label}: F1 {r.metrics.f1:.3f} (paper's protocol{beside}) -> {path}"
            )
        report = table1_markdown(results)
        if scored:
            held = transfer_markdown(list(scored.values()))
            report += f"\n\n## Held out: what a robot sees\n\n{HELD_OUT_CAPTION}\n\n{held}"
        data = model_results_data(results)
        for name, result in scored.items():
            entry = data[name]
            if isinstance(entry, dict):  # each model's figures, with its held-out ones
                entry["held_out"] = transfer_data([result])[0]
        _write_train_outputs(out, "legdet train", features, report, data)


def _train_natural(
    table: FeatureTable,
    names: list[str],
    features: list[Path],
    out: Path,
    config: Config,
    *,
    quick: bool,
    seed: int,
) -> None:
    """``legdet train --natural``: fit, score held out and save each model (the output claimed)."""
    from legdet.experiments.protocols import HELD_OUT_TITLES, finest_grouping, natural_fit
    from legdet.experiments.report import NATURAL_CAPTION, transfer_data, transfer_markdown
    from legdet.learn.export import manifest_for, save_model

    with console().status("training") as status:
        try:
            group_by = finest_grouping(table, seed)
            title = f"natural training, {HELD_OUT_TITLES[group_by]}"
            fits = {
                name: natural_fit(
                    title,
                    table,
                    name,
                    grouped=True,
                    quick=quick,
                    seed=seed,
                    progress=status.update,
                    group_by=group_by,
                )
                for name in names
            }
        except FeatureError as err:  # the tables do not fit the protocol: name them
            msg = f"{', '.join(str(p) for p in features)}: {err}"
            raise FeatureError(msg) from err
    (out / "models").mkdir(parents=True, exist_ok=True)
    for name, nf in fits.items():
        scores = nf.scores.natural
        manifest = manifest_for(
            nf.fit, table, config, nf.split, scores, seed, threshold=nf.threshold
        )
        path = save_model(nf.fit.estimator, manifest, out / "models" / f"{name}.legdet.onnx")
        console().print(
            f"{nf.fit.label}: F1 {scores.f1:.3f} held out, natural, at threshold "
            f"{nf.threshold:.3f} -> {path}"
        )
    report = f"{NATURAL_CAPTION}\n\n{transfer_markdown([nf.scores for nf in fits.values()])}"
    data = {
        name: {
            "label": nf.fit.label,
            "threshold": nf.threshold,
            "best_params": {k: str(v) for k, v in nf.fit.best_params.items()},
            "cv_f1": nf.fit.cv_f1,
            "held_out": transfer_data([nf.scores])[0],
        }
        for name, nf in fits.items()
    }
    _write_train_outputs(out, "legdet train --natural", features, report, data)


def _write_train_outputs(
    out: Path, heading: str, features: list[Path], report: str, data: Mapping[str, object]
) -> None:
    """Write ``legdet train``'s ``report.md`` and ``metrics.json`` whole, and print the report."""
    from legdet.io.atomic import atomic_write

    with atomic_write(out / "report.md") as tmp:
        names_md = ", ".join(f"`{f}`" for f in features)
        tmp.write_text(f"# {heading}\n\n{names_md}\n\n{report}\n", encoding="utf-8")
    with atomic_write(out / "metrics.json") as tmp:
        tmp.write_text(json.dumps(data, indent=2, default=str))
    print(report)  # Markdown: not wrapped to the terminal


@app.command("default-model")
def default_model(
    out: Annotated[
        Path | None,
        typer.Option(
            help="Output file; the package's own copy is replaced only when named here "
            "(make model: --out src/legdet/models/default.legdet.onnx, simulator.legdet.onnx)."
        ),
    ] = None,
    seed: Annotated[int, typer.Option(help="Seed of every random choice.")] = 0,
    real: Annotated[
        Path, typer.Option(help="The leg_tracker recordings it is trained on.")
    ] = REAL_FOLDER,
    simulator: Annotated[
        bool, typer.Option("--simulator", help="Rebuild the simulator model instead.")
    ] = False,
    recipe: Annotated[
        str,
        typer.Option(
            help="Recipe of the real-data model (legdet bench real --recipe), e.g. real-history."
        ),
    ] = "default",
) -> None:
    """Rebuild a model that ships with legdet: default (real leg_tracker scans) or simulator.

    Without ``--out`` nothing is trained: the installed package's models are never overwritten by
    default.
    """
    from legdet.model.default import default_model_path, simulator_model_path

    if out is None:
        installed = simulator_model_path() if simulator else default_model_path()
        msg = (
            f"default-model: no --out; the installed package's model {installed} is not "
            f"overwritten unless named (--out {installed}), else name another file"
        )
        raise ConfigError(msg)
    with console().status("default model") as status:
        if simulator:
            from legdet.experiments.simulator_model import build_simulator_model

            path = build_simulator_model(out, seed=seed, progress=status.update)
        else:
            from legdet.experiments.default_model import build_default_model

            path = build_default_model(
                out, folder=real, seed=seed, progress=status.update, recipe_name=recipe
            )
    console().print(f"model -> {path}")


@app.command()
def evaluate(
    model: Annotated[
        Path, typer.Argument(help="A model file (.legdet.onnx), or 'default' for the shipped one.")
    ],
    data: Annotated[list[Path], typer.Argument(help="Labelled feature tables (.parquet).")],
) -> None:
    """Evaluate a saved model on labelled feature tables (natural and balanced)."""
    from legdet.config import load_config
    from legdet.detect.history import model_rows
    from legdet.features.table import FeatureTable
    from legdet.io.tables import read_feature_table
    from legdet.learn.datasets import balance, labelled, xy
    from legdet.learn.evaluate import evaluate as score
    from legdet.learn.evaluate import format_table
    from legdet.model.default import default_model_path
    from legdet.model.file import load_model

    path = default_model_path() if str(model) == "default" else model
    table = FeatureTable.concatenate([read_feature_table(p) for p in data])
    manifest = load_model(path).manifest  # its history_ columns, from whole scans
    detect = load_config(None).detect
    table = labelled(model_rows(table, manifest.history_features, detect, manifest.history_speed))
    loaded = load_model(path, feature_set=table.feature_set, columns=table.columns)
    rows = []
    for title, part in (("natural", table), ("balanced", balance(table, 0))):
        X, y = xy(part)
        name = f"{loaded.manifest.model_name} ({title}, {int(y.sum())} legs of {y.size})"
        rows.append(
            (name, score(y, loaded.predict_proba(X), part.range, loaded.manifest.threshold))
        )
    console().print(format_table(rows))


@bench_app.command("core")
def bench_core_command(
    scans: Annotated[int, typer.Option(help="Distinct scans.")] = 500,
    repeats: Annotated[int, typer.Option(help="Passes over the scans.")] = 3,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Time segmentation + the nine paper features per LMS200 scan against the reference."""
    from rich.table import Table

    from legdet.experiments.bench.core import bench_core

    result = bench_core(n_scans=scans, repeats=repeats)
    if as_json:
        print(json.dumps(result.as_dict(), indent=2))
        return
    table = Table("implementation", "median (us/scan)", "p99 (us/scan)")
    table.add_row("legdet", f"{result.legdet.median_us:.1f}", f"{result.legdet.p99_us:.1f}")
    table.add_row(
        "reference", f"{result.reference.median_us:.1f}", f"{result.reference.p99_us:.1f}"
    )
    console().print(table)
    console().print(
        f"{result.scans} scans x {result.beams} beams, {result.segments_per_scan:.1f} segments "
        f"per scan; legdet is {result.speedup_median:.0f}x faster (median); "
        f"{result.machine['cpu']}, {result.machine['cores']} cores"
    )


@bench_app.command("batch")
def bench_batch_command(
    command: Annotated[
        str, typer.Option("--command", help="The job timed: extract or detect.")
    ] = "extract",
    recordings: Annotated[int, typer.Option(min=1, help="Simulated recordings.")] = 8,
    scans: Annotated[int, typer.Option(min=1, help="Scans per recording.")] = 2000,
    workers: Annotated[int, typer.Option(min=1, help="LocalCluster worker processes.")] = 2,
    rounds: Annotated[int, typer.Option(min=1, help="Runs of each way, in turn.")] = 1,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Many recordings on a Dask LocalCluster against one process, side by side."""
    from legdet.batch import Job
    from legdet.cli.jobs import DetectJob, ExtractJob
    from legdet.config import Config
    from legdet.experiments.bench.batch import bench_batch

    jobs: dict[str, Job] = {"extract": ExtractJob(None, Config()), "detect": DetectJob()}
    if command not in jobs:
        msg = f"--command {command!r}: expected extract or detect"
        raise typer.BadParameter(msg, param_hint="--command")
    with console().status(f"bench batch: {recordings} recordings of {scans} scans"):
        result = bench_batch(
            command,
            jobs[command],
            n_recordings=recordings,
            n_scans=scans,
            workers=workers,
            rounds=rounds,
        )
    if as_json:
        print(json.dumps(result.as_dict(), indent=2))
        return
    console().print(
        f"{command}: {recordings} recordings x {scans} scans; one process "
        f"{', '.join(f'{t:.1f}' for t in result.one_process_s)} s, LocalCluster of {workers} "
        f"{', '.join(f'{t:.1f}' for t in result.cluster_s)} s: {result.speedup:.2f}x "
        f"({result.speedup_after_start:.2f}x after its start-up of "
        f"{', '.join(f'{t:.1f}' for t in result.cluster_idle_s)} s); "
        f"same results: {result.same_results}; load {result.load_average_start} -> "
        f"{result.load_average_end}; {result.machine['cpu']}, {result.machine['cores']} cores"
    )


@bench_app.command("startup")
def bench_startup_command(
    bag: Annotated[Path, typer.Option(help="A ROS 1 bag with one LaserScan topic.")] = REAL_FOLDER
    / "demo_stationary_simple_environment.bag",
    repeats: Annotated[int, typer.Option(min=1, help="Runs of each command (median).")] = 3,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Whole commands as processes (start-up included) beside the per-scan loop."""
    from rich.table import Table

    from legdet.experiments.bench.startup import bench_startup

    with console().status("bench startup"):
        result = bench_startup(bag, repeats)
    if as_json:
        print(json.dumps(result.as_dict(), indent=2))
        return
    table = Table("figure", "wall", "CPU", "goal", "met (wall)", "met (CPU)")
    rows = (
        ("legdet --help (s)", result.help_s, "help_s"),
        ("legdet info BAG (s)", result.info_s, None),
        ("legdet detect BAG --out X.jsonl (s)", result.detect_s, "detect_wall_s"),
        (
            "detect: scans/s after start-up",
            result.scans_per_s_after_startup,
            "scans_per_s_after_startup",
        ),
        ("read one scan from the bag (us)", result.read_us_per_scan, "read_us_per_scan"),
        ("detect one scan in memory (us)", result.detect_loop_us_per_scan, None),
    )
    for label, figure, goal_name in rows:
        goal = "scans_per_s_after_startup" if goal_name == "scans_per_s_" else goal_name
        cells = (
            ["-", "-"]
            if figure is None
            else [f"{v:,.3g}" if v < 100 else f"{v:,.0f}" for v in (figure.wall, figure.cpu)]
        )
        table.add_row(
            label,
            *cells,
            "" if goal is None else f"{result.goals[goal]:g}",
            "" if goal is None else ("yes" if result.goals_met_wall[goal] else "no"),
            "" if goal is None else ("yes" if result.goals_met_cpu[goal] else "no"),
        )
    console().print(table)
    console().print(
        f"{result.bag}: {result.scans} scans; median of {result.repeats} runs; load average "
        f"{result.load_average[0]:.1f}; "
        f"{result.machine['cpu']}, {result.machine['cores']} cores"
    )


@bench_app.command("sim")
def bench_sim_command(
    scans: Annotated[int, typer.Option(help="Scans per scenario.")] = 2000,
    sensor_name: Annotated[str, typer.Option("--sensor", help="Sensor preset.")] = "sick_lms200",
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Simulated scans per second on one core, for each scenario."""
    from rich.table import Table

    from legdet.experiments.bench.sim import bench_sim

    result = bench_sim(n_scans=scans, sensor_name=sensor_name)
    if as_json:
        print(json.dumps(result.as_dict(), indent=2))
        return
    table = Table("scenario", "scans / s")
    for name, rate in result.scans_per_second.items():
        table.add_row(name, f"{rate:,.0f}")
    console().print(table)
    console().print(f"{scans} {sensor_name} scans each; {result.machine['cpu']}, one thread")


@bench_app.command("segmentation")
def bench_segmentation_command(
    scans: Annotated[int, typer.Option(help="Simulated scans.")] = 300,
    real: Annotated[
        Path | None, typer.Option(help="leg_tracker folder with positive_*_extracted.bag.")
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Compare segmentation settings: legs cut out whole, merged or split."""
    from rich.table import Table

    from legdet.experiments.bench.segmentation import bench_segmentation

    scores = bench_segmentation(n_scans=scans, real=real)
    if as_json:
        print(json.dumps([s.as_dict() for s in scores], indent=2))
        return
    table = Table("setting", "whole", "merged", "split", "seg/scan", "real match", "real seg/scan")
    for s in scores:
        table.add_row(
            s.setting,
            f"{s.whole:.3f}",
            f"{s.merged:.3f}",
            f"{s.split:.3f}",
            f"{s.segments_per_scan:.1f}",
            "-" if s.real_matched is None else f"{s.real_matched:.3f}",
            "-" if s.real_segments_per_scan is None else f"{s.real_segments_per_scan:.1f}",
        )
    console().print(table)
    console().print(
        f"{scores[0].legs} simulated legs in {scans} LMS200 scans (group and random scenarios)"
    )


@bench_app.command("autolabel")
def bench_autolabel_command(
    scans: Annotated[int, typer.Option(help="Simulated scans in all.")] = 600,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
    config_path: ConfigOption = None,
) -> None:
    """Auto-label quality against the simulator's truth: keypoint noise, calibration errors."""
    from legdet.config import load_config
    from legdet.experiments.bench.autolabel import bench_autolabel, sweep_markdown

    result = bench_autolabel(n_scans=scans, config=load_config(config_path))
    if as_json:
        print(json.dumps(result.as_dict(), indent=2))
        return
    print(sweep_markdown(result.rows))  # Markdown: not wrapped to the terminal
    console().print(
        f"{result.scans} scans ({', '.join(result.scenarios)}); labeller "
        f"{result.ms_per_scan:.1f} ms per scan; goal (precision >= 0.99, recall >= 0.9) "
        + ("met" if result.meets_goal else "not met")
        + f" at the defaults; {result.machine['cpu']}"
    )


@bench_app.command("people")
def bench_people_command(
    model: Annotated[
        Path | None,
        typer.Option(help="Model file or shipped name (default: the shipped simulator model)."),
    ] = None,
    scenario: Annotated[
        list[str] | None, typer.Option(help="Scenario, repeatable (default: group, random).")
    ] = None,
    seed: Annotated[
        list[int] | None, typer.Option(help="Seed, repeatable (default: held-out 2000-2007).")
    ] = None,
    scans: Annotated[int, typer.Option(min=1, help="Scans per scene.")] = 300,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
    config_path: ConfigOption = None,
) -> None:
    """People AP at 0.3/0.5 m, peak F1 and CLEAR-MOT on held-out simulated scenes."""
    from legdet.config import load_config
    from legdet.experiments.bench.people import (
        BENCH_SCENARIOS,
        HELD_OUT_SEEDS,
        bench_people,
        people_markdown,
    )

    with console().status("bench people") as status:
        result = bench_people(
            model,
            None if config_path is None else load_config(config_path),
            scenarios=scenario or BENCH_SCENARIOS,
            seeds=seed or HELD_OUT_SEEDS,
            n_scans=scans,
            progress=status.update,
        )
    if as_json:
        print(json.dumps(result.as_dict(), indent=2))
        return
    print(people_markdown(result.rows))  # Markdown: not wrapped to the terminal
    console().print(f"model {result.model}, {result.n_scans} scans per scene")


@bench_app.command("background")
def bench_background_command(
    folder: Annotated[
        Path,
        typer.Option(help="Folder of the leg_tracker bags (hand-labelled positive bags)."),
    ] = REAL_FOLDER,
    rooms: Annotated[
        int,
        typer.Option(min=0, help="Simulated rooms of a standing scanner, answer known (0: none)."),
    ] = 8,
    scans: Annotated[int, typer.Option(min=2, max=10_000, help="Scans per simulated room.")] = 300,
    config_path: ConfigOption = None,
) -> None:
    """Score labels from a standing scanner's background: simulated truth, real hand labels."""
    from legdet.config import load_config
    from legdet.experiments.bench.background import (
        background_markdown,
        score_folder,
        score_simulated,
        simulated_markdown,
    )

    if not folder.is_dir():
        msg = f"{folder}: no such folder of real recordings (the leg_tracker bags)"
        raise DataFileError(msg)
    config = load_config(config_path)
    with console().status("bench background") as status:
        simulated = score_simulated(config, rooms, scans) if rooms else {}
        status.update("bench background: the hand-labelled bags")
        scores = score_folder(folder, config)
    if simulated:
        print(simulated_markdown(simulated, scans))  # Markdown: not wrapped to the terminal
    print("\nthe leg_tracker bags' hand labels (legs only, often one leg of a person):")
    print(background_markdown(scores))


@bench_app.command("real")
def bench_real_command(
    folder: Annotated[
        Path,
        typer.Option(help="Folder of real recordings (leg_tracker layout)."),
    ] = REAL_FOLDER,
    model: Annotated[
        list[Path] | None,
        typer.Option(
            help="Model file or shipped name to score as it is, repeatable (default: default)."
        ),
    ] = None,
    recipe: Annotated[
        list[str] | None,
        typer.Option(
            help="Training recipe to score by grouped cross-validation, repeatable "
            "(default, real-history, ...; an unknown name lists them all)."
        ),
    ] = None,
    out: Annotated[
        Path | None, typer.Option("--out", help="Write the scoreboards as JSON. " + REPLACED_FILE)
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
    config_path: ConfigOption = None,
) -> None:
    """Leg and people figures on real recordings: natural distribution, grouped by recording."""
    from legdet.config import load_config
    from legdet.experiments.bench.real import (
        STANDING_BAG,
        score_model,
        score_standing,
        scoreboard_markdown,
        standing_markdown,
        write_scoreboard,
    )
    from legdet.experiments.default_model import score_recipe
    from legdet.model.default import shipped_model_path
    from legdet.model.file import load_model

    if not folder.is_dir():
        msg = f"{folder}: no such folder of real recordings (the leg_tracker bags)"
        raise DataFileError(msg)
    config = load_config(config_path)
    models = [
        load_model(shipped_model_path(p)) for p in model or ([] if recipe else [Path("default")])
    ]
    boards = []
    standing = []
    with console().status("bench real") as status:
        for loaded in models:
            status.update(f"scoring {loaded.path.name}")
            boards.append(score_model(loaded, folder, config))
            if (folder / STANDING_BAG).is_file():
                scores = score_standing(loaded, folder / STANDING_BAG, config)
                standing.append((loaded.path.name, scores))
        for name in recipe or []:
            board, held_out, coarser = score_recipe(name, folder, config, progress=status.update)
            boards += [board, *coarser]
            if held_out is not None:
                standing.append((f"recipe {name} (each half held out)", held_out))
    if out is not None:
        write_scoreboard(boards, out)
    if as_json:
        print(json.dumps([b.as_dict() for b in boards], indent=2))
        return
    print(scoreboard_markdown(boards))  # Markdown: not wrapped to the terminal
    if standing:
        print("A standing scanner (labels from its background, `legdet label --background`):\n")
        print(standing_markdown(standing))


@bench_app.command("realism")
def bench_realism_command(
    folder: Annotated[
        Path,
        typer.Option(help="Folder of real recordings (leg_tracker layout)."),
    ] = Path("..") / "shared" / "data" / "leg_tracker",
    scans: Annotated[int, typer.Option(min=1, help="Scans simulated per scene.")] = 600,
    seed: Annotated[int, typer.Option(help="Seed of the scenes, folds and classifier.")] = 0,
    out: Annotated[
        Path,
        typer.Option(
            "--out", help="Folder for realism.json and realism_legs.png. " + REPLACED_FOLDER
        ),
    ] = Path("out") / "realism",
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
    config_path: ConfigOption = None,
) -> None:
    """How far simulated legs and clutter are from real ones: a domain classifier's ROC-AUC."""
    from legdet.config import load_config
    from legdet.experiments.bench.realism import (
        bench_realism,
        realism_markdown,
        write_realism,
    )

    if not folder.is_dir():
        msg = f"{folder}: no such folder of real recordings (the leg_tracker bags)"
        raise DataFileError(msg)
    with console().status("bench realism"):
        result = bench_realism(folder, scans, seed, load_config(config_path))
    json_path, png = write_realism(result, out)
    if as_json:
        print(json.dumps(result.as_dict(), indent=2))
        return
    print(realism_markdown(result))  # Markdown: not wrapped to the terminal
    print(f"wrote {json_path} and {png}")


@bench_app.command("resolution")
def bench_resolution_command(
    train_rooms: Annotated[int, typer.Option(min=1, help="Training rooms per scanner.")] = 24,
    test_rooms: Annotated[int, typer.Option(min=1, help="Test rooms per scanner.")] = 12,
    scans: Annotated[int, typer.Option(min=1, max=10_000, help="Scans per room.")] = 40,
    seed: Annotated[int, typer.Option(min=0, help="First room seed; seed of the fits.")] = 0,
    sensor: Annotated[
        list[str] | None,
        typer.Option(help="Scanner preset, repeatable (default: 0.25, 0.35, 0.5, 1 degree)."),
    ] = None,
    features: Annotated[
        list[str] | None,
        typer.Option(help="Feature set, repeatable (default: surround, portable)."),
    ] = None,
    out: Annotated[Path | None, typer.Option("--out", help="Write the result as JSON.")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
    config_path: ConfigOption = None,
) -> None:
    """Train on one scanner's resolution, test on others (simulated rooms): F1 lost."""
    from legdet.config import load_config
    from legdet.experiments.bench.resolution import (
        FEATURE_SETS,
        SENSORS,
        bench_resolution,
        resolution_markdown,
        write_resolution,
    )
    from legdet.io.outputs import check_output

    if out is not None:
        check_output(out, [], suffixes=(".json",))
    with console().status("bench resolution") as status:
        result = bench_resolution(
            load_config(config_path),
            train_rooms=train_rooms,
            test_rooms=test_rooms,
            scans=scans,
            seed=seed,
            sensors=tuple(sensor) if sensor else SENSORS,
            feature_sets=tuple(features) if features else FEATURE_SETS,
            progress=status.update,
        )
    if out is not None:
        write_resolution(result, out)
    if as_json:
        print(json.dumps(result.as_dict(), indent=2))
        return
    print(resolution_markdown(result))  # Markdown: not wrapped to the terminal


def main() -> None:
    """Run the command line; a legdet error or a missing extra is one line on stderr, status 1."""
    reconfigure = getattr(sys.stdout, "reconfigure", None)
    if reconfigure is not None:  # print a file name that is not UTF-8 as its bytes, never fail
        reconfigure(errors="surrogateescape")
    try:
        app()
    except LegdetError as err:
        print_error(f"error: {one_line(str(err))}\n")
        sys.exit(1)
    except ImportError as err:  # a library of an extra that this install has not got
        command = next((a for a in sys.argv[1:] if not a.startswith("-")), None)
        line = missing_extra(err, command)
        if line is None:
            raise
        print_error(f"error: {line}\n")
        sys.exit(1)
