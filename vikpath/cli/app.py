"""The ``vikpath`` command line: parse (:mod:`.options`), call
:mod:`vikpath.commands`, format (:mod:`.output`). No planning logic here.

Exit codes: 0 success (a path found), 1 no path, 2 bad input (one line on
stderr naming the problem).
"""

from __future__ import annotations

import sys
from pathlib import Path

import typer

from ..baselines.names import PLANNER_NAMES
from ..core.defaults import DEFAULT_W_H, DEFAULT_W_O, DEFAULT_W_S
from ..core.errors import InputError
from ..core.version import __version__
from ..evaluate.paper import ALL_TABLES
from ..io import strict_json
from .options import (
    COUNT,
    GREY,
    INT,
    PATH,
    REAL,
    SEED,
    WEIGHT,
    Border,
    Connectivity,
    OneLineErrors,
    OutputFormat,
    int_list,
    number_list,
    parse_xy,
    real_pair,
    share_range,
    user_errors,
)
from .output import model_progress, write_plan_report

app = typer.Typer(
    cls=OneLineErrors,
    add_completion=False,
    pretty_exceptions_enable=False,
    context_settings={"help_option_names": ["-h", "--help"]},
)

# (light modules: --help names the planners and tables without loading them, or numba)
PAPER_TABLES = tuple(ALL_TABLES)


def _print_version(value: bool) -> None:
    if value:
        typer.echo(f"vikpath {__version__}")
        raise typer.Exit()


@app.callback(invoke_without_command=True)
def _top(
    ctx: typer.Context,
    version: bool = typer.Option(False, "--version", is_eager=True, callback=_print_version,
                                 help="Print vikpath's version and exit."),
) -> None:
    """Grid path planning that keeps paths away from obstacles and free of sharp turns.

    Start with: vikpath plan MAP --start X,Y --goal X,Y (vikpath plan -h for the options).
    """
    if ctx.invoked_subcommand is None:  # bare `vikpath`: the help, and success
        typer.echo(ctx.get_help())
        raise typer.Exit()


@app.command()
@user_errors
def plan(
    ctx: typer.Context,
    map_spec: str = typer.Argument(..., metavar="MAP",
                                   help="PNG/JPEG, .npy/.npz, MovingAI .map, FILE.h5[:SPLIT/]INDEX, a ROS "
                                        "map MAP.yaml (map_server/Nav2: YAML + PGM/PNG), or - for a PNG on stdin."),
    start: str | None = typer.Option(None, show_default=False,
                                        help="Start cell X,Y (x = column, y = row, origin top-left); with "
                                             "--world, X,Y metres in the map frame. Required unless --queries."),
    goal: str | None = typer.Option(None, show_default=False,
                                       help="Goal cell X,Y (or metres with --world). Required unless --queries."),
    queries: str | None = typer.Option(None, "--queries", metavar="FILE|-",
                                          help="Many queries on one map: one sx,sy,gx,gy a line (# comments), "
                                               "from a file or - for stdin; answers one JSON object a line "
                                               "(with \"line\": N), each flushed as it is written."),
    cost: str = typer.Option("model", help="P source: 'model' (the learned P from --model, by default "
                                           "the bundled Vision Kansformer), 'geometric' (from obstacle "
                                           "distance), 'target' (R(I), the proximity target the model "
                                           "learns), or a P store FILE.h5[:SPLIT/INDEX] / .npy."),
    model: Path | None = typer.Option(None, help="Vision Kansformer model file for --cost model "
                                                    "(default: the bundled one)."),
    w_h: float = typer.Option(DEFAULT_W_H, "--w-h", parser=WEIGHT, help="Heuristic weight w_h."),
    w_o: float = typer.Option(DEFAULT_W_O, "--w-o", parser=WEIGHT, help="Obstacle-proximity weight w_o."),
    w_s: float = typer.Option(DEFAULT_W_S, "--w-s", parser=WEIGHT, help="Smoothness (turning) weight w_s."),
    connectivity: Connectivity = typer.Option(Connectivity.four, help="4 or 8 neighbours."),
    output_format: OutputFormat = typer.Option(OutputFormat.json, "--format", help="json, csv or text."),
    render: Path | None = typer.Option(None, parser=PATH, metavar="OUT.png|OUT.jpg",
                                       help="Write a picture of the map and path, with a legend and a scale "
                                            "bar: PNG for .png, JPEG for .jpg/.jpeg (other names are refused); "
                                            "missing folders are made (docs/formats.md)."),
    invert: bool = typer.Option(False, help="Images: light pixels are obstacles."),
    threshold: int = typer.Option(128, parser=GREY, help="Images: grey level splitting obstacle from free."),
    unknown: str | None = typer.Option(None, metavar="obstacle|free|infer",
                                          help="ROS maps: what cells not known to be free (unknown, or "
                                               "scale/raw values between free and occupied) are. Default "
                                               "obstacle, the safe choice: the path stays in mapped free space. "
                                               "infer: the learned P infers them; the path may enter them, "
                                               "except where P makes them obstacles (docs/observed.md)."),
    visible: str | None = typer.Option(None, "--visible", metavar="MASK",
                                          help="A partly observed map (not ROS): MASK (an image, light = "
                                               "observed, dark = unknown, or a .npy of 1 = observed, 0 = "
                                               "unknown) of the map's size; the learned P infers the unknown "
                                               "cells, as --unknown infer."),
    world: bool = typer.Option(False, "--world", help="ROS maps: --start/--goal are metres in the map frame; "
                                                      "the JSON adds path_world (the path in metres, "
                                                      "cell centres), csv/text print metres."),
    border: Border = typer.Option(Border.free, help="What lies outside the map: 'free' (the paper's "
                                                    "convention) or 'obstacle' for a map whose edge is a "
                                                    "wall (obstacle distance, P, metrics)."),
    workers: int | None = typer.Option(None, parser=INT, help="With --queries: threads planning the queries that "
                                                     "have arrived (default: up to 2 cores)."),
    live: bool = typer.Option(False, "--live", help="With --queries that hold update lines: keep the learned "
                                                    "P's parts from the start (12-29 bytes a cell), so that "
                                                    "the first update is as fast as the next (docs/live.md)."),
    robot_radius: float | None = typer.Option(None, "--robot-radius", metavar="R", parser=REAL,
                                                 help="The robot's radius: cells closer than R to an obstacle "
                                                      "(on ROS maps also to a cell --unknown makes one) are not "
                                                      "entered. Metres on ROS maps, cells otherwise; the JSON's "
                                                      "metrics.min_clearance says how close the path came."),
    clearance: float | None = typer.Option(None, "--clearance", metavar="D", parser=REAL,
                                              help="Where the obstacle term reaches 0: D metres from obstacles "
                                                   "on ROS maps, cells otherwise (default: the paper's, 5 cells "
                                                   "for the learned P and R(I), 6 for the geometric P). The "
                                                   "learned P is inferred on the map resampled to that scale."),
    smooth: bool = typer.Option(False, "--smooth", help="Also give the path as a few straight segments: the JSON "
                                                        "adds waypoints (cells; waypoints_world [x, y, yaw] with "
                                                        "--world) and their length, clearance and turns; csv/text "
                                                        "print the waypoints. Never closer to an obstacle than the "
                                                        "grid path or --robot-radius."),
    max_memory: str | None = typer.Option(None, "--max-memory", metavar="SIZE",
                                             help="Refuse, before planning, a map whose search would need "
                                                  "more memory than this (e.g. 8G; default: what is available)."),
) -> None:
    """Plan a safe, smooth path on MAP from --start to --goal (or one per line of --queries).

    Maps: in images dark pixels are obstacles (--invert for the opposite,
    --threshold moves the split); in .npy/.npz arrays 1 = obstacle, 0 = free
    (maps.npy:INDEX picks one map of a stack); FILE.h5:INDEX is test map
    INDEX of a vikpath store (FILE.h5:train/INDEX another split); ROS
    MAP.yaml is read as Nav2 reads it. Coordinates are x,y: x = column,
    y = row, origin top-left (with --world on ROS maps: metres in the map
    frame).

    Exit codes: 0 a path was found; 1 no path (the JSON is still printed,
    "found": false); 2 bad input, with one line on stderr naming it.

    Examples (from the repository root; python examples/make_examples.py
    makes the maps):

    $ vikpath plan examples/forest_64.png --start 2,2 --goal 61,61

    $ vikpath plan examples/ros_room.yaml --world --start 1.5,4.2 --goal 7,0.25
    """
    if queries is not None:
        if start is not None or goal is not None:
            raise InputError("--queries takes the start and goal from each line: drop --start/--goal")
        if render is not None:
            raise InputError("--render draws one path: it does not combine with --queries")
    elif workers is not None:
        raise InputError("--workers plans --queries on threads: it needs --queries")
    elif live:
        raise InputError("--live keeps the learned P's parts for --queries' update lines: it needs --queries")
    else:
        for name, value in (("--start", start), ("--goal", goal)):
            if value is None:  # as click words it for a required option
                ctx.fail(f"Missing option '{name}'.")
    from ..commands.startup import skip_numba_blas_probe
    from ..core.memory import parse_size

    memory_limit = None if max_memory is None else parse_size(max_memory)
    skip_numba_blas_probe()
    if queries is not None:
        from ..commands.plan_stream import stream_queries

        raise typer.Exit(stream_queries(map_spec, queries, output_format=output_format.value, cost=cost,
                                        model=model, w_h=w_h, w_o=w_o, w_s=w_s,
                                        connectivity=int(connectivity.value), invert=invert,
                                        threshold=threshold, unknown=unknown, world=world,
                                        border=border.value, workers=workers, max_memory=memory_limit,
                                        robot_radius=robot_radius, smooth=smooth, clearance=clearance,
                                        visible=visible, live=live))
    from ..commands.plan import parse_metres, plan_on_map

    parse = parse_metres if world else parse_xy
    report = plan_on_map(map_spec, parse("--start", start), parse("--goal", goal),
                         cost=cost, model=model, w_h=w_h, w_o=w_o, w_s=w_s,
                         connectivity=int(connectivity.value), render=render,
                         invert=invert, threshold=threshold, unknown=unknown, world=world,
                         border=border.value, max_memory=memory_limit, robot_radius=robot_radius,
                         smooth=smooth, clearance=clearance, visible=visible)
    write_plan_report(report, output_format)


@app.command()
@user_errors
def prepare(
    name: str = typer.Argument(..., help="Data set: mp, bf, tmp, city, game, transpath, files or synthetic."),
    source: Path | None = typer.Option(None, "--from", help="Where the source data is (a folder, or a file for 'files')."),
    out: Path | None = typer.Option(None, help="Map store to write (default datasets/NAME.h5)."),
    download: bool = typer.Option(False, help="Fetch the public source first (needs internet)."),
    seed: int = typer.Option(39, parser=SEED, help="Seed for every random choice."),
    maps: int | None = typer.Option(None, parser=INT, help="Maps after augmentation (paper's value by default)."),
    originals: int | None = typer.Option(None, parser=INT, help="Original maps before augmentation."),
    size: int | None = typer.Option(None, parser=INT, help="Map side in cells (64 by default)."),
    splits: str | None = typer.Option(None, help="Train,val,test fractions of the originals, e.g. 0.8,0.1,0.1."),
    rotate: bool | None = typer.Option(None, "--rotate/--no-rotate", help="Quarter-turn rotations."),
    mirror: bool | None = typer.Option(None, "--mirror/--no-mirror", help="Mirrored copies."),
    translation_step: int = typer.Option(4, parser=INT, help="Cells between translated copies."),
    tasks_per_map: int = typer.Option(1, parser=INT, help="Start-goal tasks drawn per map."),
    connectivity: Connectivity = typer.Option(Connectivity.eight, help="Moves for task distances: 4 or 8."),
    min_distance: int = typer.Option(1, parser=INT, help="Least start-goal distance in moves."),
    min_fraction: float = typer.Option(0.55, parser=REAL, help="Least start-goal distance as a fraction of the farthest cell from the goal."),
    min_obstacles: float = typer.Option(0.05, parser=REAL, help="Crops: least obstacle fraction."),
    max_obstacles: float = typer.Option(0.6, parser=REAL, help="Crops: largest obstacle fraction."),
    min_connected: float = typer.Option(0.95, parser=REAL, help="Crops: least share of free cells in the largest free region."),
    kinds: str | None = typer.Option(None, help="MP types or synthetic kinds, comma-separated (synthetic: forest,bugtraps,gaps,maze by default; also rooms,corridors,streets,caves,open,mixed, or all)."),
    quiet: bool = typer.Option(False, help="No progress bars."),
) -> None:
    """Build a map store (maps and start-goal tasks, HDF5) from a public data set.

    Example (synthetic maps, no download):

    $ vikpath prepare synthetic --out maps.h5 --originals 200 --maps 200
    """
    import shlex

    from ..data.builders import PrepareOptions
    from ..data.builders import prepare as build

    options = PrepareOptions(
        seed=seed, size=size, maps=maps, originals=originals,
        split_fractions=number_list("--splits", splits, 3), rotations=rotate, mirrors=mirror,
        translation_step=translation_step, tasks_per_map=tasks_per_map,
        connectivity=int(connectivity.value), min_distance=min_distance, min_fraction=min_fraction,
        min_obstacles=min_obstacles, max_obstacles=max_obstacles, min_connected=min_connected,
        kinds=tuple(kinds.split(",")) if kinds else None)
    if download:
        from ..data.download import download_source

        source = download_source(name, source)
    out = out or Path("datasets") / f"{name}.h5"
    summary = build(name, source, out, options, command=shlex.join(sys.argv), progress=not quiet)
    counts = ", ".join(f"{split} {info['maps']} maps / {info['tasks']} tasks"
                       for split, info in summary.items())
    typer.echo(f"wrote {out}: {counts}")


@app.command()
@user_errors
def inspect(
    file: Path = typer.Argument(..., help="A map store or P store (.h5)."),
    render: Path | None = typer.Option(None, help="Write PNGs of a few maps into this folder."),
    split: str = typer.Option("test", help="Split to render."),
    count: int = typer.Option(4, parser=INT, help="How many maps to render."),
    as_json: bool = typer.Option(False, "--json", help="Print the summary as JSON."),
) -> None:
    """Print what a prepared HDF5 file holds; optionally render a few maps.

    Example:

    $ vikpath inspect maps.h5 --render pictures/ --count 2
    """
    from ..data.inspect import format_summary, render_maps, summarise

    summary = summarise(file)
    typer.echo(strict_json.dumps(summary) if as_json else format_summary(summary))
    if render is not None:
        for written in render_maps(file, render, split=split, count=count):
            typer.echo(f"wrote {written}")


@app.command()
@user_errors
def train(
    data: list[Path] = typer.Argument(..., metavar="DATA.h5...",
                                      help="Map stores with train (and val) splits; several are joined."),
    out: Path = typer.Option(..., help="Best model file; the latest epoch goes beside it as *.last.pt."),
    preset: str = typer.Option("tiny", help="paper (Section 4.2), tiny (CPU-sized) or general (the bundled "
                                            "model's: tiny with our options below)."),
    epochs: int | None = typer.Option(None, parser=COUNT, help="Epochs (default: the preset's)."),
    device: str = typer.Option("auto", help="auto, cpu or cuda."),
    resume: bool = typer.Option(False, help="Continue from OUT's *.last.pt checkpoint, with its settings "
                                            "(only --epochs can change)."),
    backbone: str | None = typer.Option(None, help="kansformer (default), vit (MLP feed-forward) or mamba "
                                                      "(Vision Mamba: bidirectional selective state-space blocks)."),
    teacher: str = typer.Option("auto", help="auto: use ImageNet weights if found; imagenet: require them; none."),
    teacher_weights: Path | None = typer.Option(None, help="torchvision vit_b_16-c867db91.pth."),
    vgg_weights: Path | None = typer.Option(None, help="torchvision vgg16-397923af.pth."),
    seed: int = typer.Option(39, parser=SEED, help="Seed for initialisation, shuffling and masks."),
    threads: int = typer.Option(0, parser=INT, help="CPU threads for torch (0: torch's default)."),
    max_minutes: float = typer.Option(0.0, parser=REAL, help="Stop after the last epoch that fits this budget (0: none)."),
    maps_per_epoch: int | None = typer.Option(None, parser=INT, help="Train maps per epoch, a fresh random subset "
                                                             "each epoch (default: the preset's; 0: all)."),
    visible_weight: float | None = typer.Option(None, parser=REAL, help="Ours: weight of the BCE over the visible cells "
                                                              "beside the masked cells' (paper: 0)."),
    unmasked_fraction: float | None = typer.Option(None, parser=REAL, help="Ours: share of maps fed with no mask (paper: 0)."),
    select_by: str | None = typer.Option(None, help="val_bce (paper) or val_unmasked_mse: what picks the "
                                                       "best epoch and stops early."),
    mask_channel: bool | None = typer.Option(None, "--mask-channel/--no-mask-channel",
                                                help="Ours: the mask M as a second input channel."),
    head_skip: bool | None = typer.Option(None, "--head-skip/--no-head-skip",
                                             help="Ours: the head's convolutions also see the input."),
    conv_channels: str | None = typer.Option(None, help="The head's convolution widths, e.g. 16,16,8,3 "
                                                           "(the last is C, averaged into A)."),
    init: Path | None = typer.Option(None, parser=PATH, help="Fine-tune this model file: its network and weights, "
                                                   "the preset's training settings, a fresh schedule."),
    mask_ratio: str | None = typer.Option(None, help="LOW,HIGH: the share of each map's cells hidden, drawn "
                                                        "per map (default: the preset's, 0.15,0.20)."),
    lr: float | None = typer.Option(None, parser=REAL, help="Peak learning rate (default: the preset's)."),
) -> None:
    """Train the Vision Kansformer P model by masked reconstruction (self-supervised).

    Example (a toy run; needs torch):

    $ vikpath train maps.h5 --out model.pt --epochs 1 --maps-per-epoch 100
    """
    from ..commands.train import train_model

    with model_progress("loss", "rate") as progress:
        try:
            result = train_model(
                list(data), out, preset=preset, epochs=epochs, device=device, resume=resume, backbone=backbone,
                teacher=teacher, teacher_weights=teacher_weights, vgg_weights=vgg_weights, seed=seed,
                threads=threads, max_minutes=max_minutes, maps_per_epoch=maps_per_epoch,
                visible_weight=visible_weight, unmasked_fraction=unmasked_fraction, select_by=select_by,
                mask_channel=mask_channel, head_skip=head_skip,
                conv_channels=int_list("--conv-channels", conv_channels), init=init,
                mask_ratio=real_pair("--mask-ratio", mask_ratio), lr=lr, progress=progress,
                log=progress.console.print)
        except RuntimeError as error:
            from ..model.training import TrainingStopped  # torch is there: train_model needed it

            if not isinstance(error, TrainingStopped):
                raise
            typer.echo(f"vikpath: {error}", err=True)
            raise typer.Exit(1) from None
    best = result.best
    typer.echo(f"best model (epoch {best.get('epoch')}, val BCE {best.get('val_bce', float('nan')):.4f}): "
               f"{result.best_path}; latest state: {result.last_path}")


@app.command()
@user_errors
def probmap(
    source: str = typer.Argument(..., metavar="DATA.h5|MAP", help="A map store (all splits) or one map spec."),
    out: Path = typer.Option(..., help="P store to write (.h5)."),
    model: Path | None = typer.Option(None, help="Model file (default: the bundled model)."),
    device: str = typer.Option("auto", help="auto, cpu or cuda."),
    batch_size: int = typer.Option(64, parser=COUNT, help="Maps per forward pass."),
    threads: int = typer.Option(0, parser=INT, help="CPU threads for the torch engine (0: torch's default); "
                                        "the numpy engine uses every core."),
    split: list[str] | None = typer.Option(None, help="Only these splits of a store (repeatable)."),
    invert: bool = typer.Option(False, help="Images: light pixels are obstacles."),
    threshold: int = typer.Option(128, parser=GREY, help="Images: grey level splitting obstacle from free."),
    compress: bool = typer.Option(False, help="gzip the P store (a third smaller, about 0.5 ms more per 64x64 map)."),
    unknown: str | None = typer.Option(None, metavar="obstacle|free|infer",
                                          help="One ROS map: what its unknown cells are (infer: the model "
                                               "infers them, as plan --unknown infer)."),
    visible: str | None = typer.Option(None, "--visible", metavar="MASK",
                                          help="One map (not ROS): the cells observed (as plan --visible); "
                                               "the model infers the others."),
) -> None:
    """Compute obstacle probability maps P with a trained model.

    Example (the bundled model; --model FILE for another):

    $ vikpath probmap maps.h5 --split test --out P.h5
    """
    from ..commands.startup import skip_numba_blas_probe

    skip_numba_blas_probe()
    from ..commands.probmap import compute_prob_store
    from ..model.inference import resolve_device

    with model_progress() as progress:
        counts = compute_prob_store(source, out, model_path=model, device=resolve_device(device),
                                    batch_size=batch_size, threads=threads or None, splits=split,
                                    invert=invert, threshold=threshold, compress=compress,
                                    progress=progress, unknown=unknown, visible=visible)
    typer.echo(f"wrote {out}: " + ", ".join(f"{split} {n} maps" for split, n in counts.items()))


@app.command(name="eval")
@user_errors
def evaluate(
    inputs: list[str] = typer.Argument(..., metavar="DATA.h5 | SHARD.csv...",
                                       help="A map store; with --merge, the shard CSVs to combine."),
    split: str = typer.Option("test", help="Split of DATA.h5 to evaluate."),
    probmap: str | None = typer.Option(None, help="P store (from vikpath probmap) for the learned P, or "
                                                     "'geometric' for the geometric P as a labelled stand-in."),
    model: str | None = typer.Option(None, help="Vision Kansformer MODEL.pt (or 'bundled') to compute P."),
    planners: str = typer.Option("all", help="Comma list of planners (" + ", ".join(PLANNER_NAMES) + "), "
                                             "or a group: all, table1, ablation, non-learned, hidden."),
    assignments: list[str] = typer.Option([], "--set", metavar="PLANNER.PARAM=VALUE",
                                          help="Override a planner parameter, e.g. wastar.w=2 (repeatable)."),
    out: Path | None = typer.Option(None, help="Per-query rows as CSV (with the settings on line 1)."),
    json_path: Path | None = typer.Option(None, "--json", help="Settings and averages as JSON."),
    markdown: Path | None = typer.Option(None, help="The table as Markdown."),
    latex: Path | None = typer.Option(None, help="The table as LaTeX."),
    shard: str | None = typer.Option(None, metavar="I/N", help="Run only the I-th (0-based) of N task blocks."),
    merge: bool = typer.Option(False, "--merge", help="Combine shard CSVs instead of running."),
    workers: int | None = typer.Option(None, parser=INT, help="Worker processes (default: up to 2 cores)."),
    limit: int | None = typer.Option(None, parser=INT, help="Evaluate only the first N tasks (of the shard)."),
    paper: str | None = typer.Option(None, help="Show the paper's numbers beside ours: "
                                                   + ", ".join(PAPER_TABLES) + "."),
    title: str = typer.Option("", help="Table title."),
    quiet: bool = typer.Option(False, help="No progress bar."),
    figures: Path | None = typer.Option(None, "--figures", metavar="DIR",
                                           help="Write the paper's qualitative figure: one PNG per query, "
                                                "a panel per planner's path plus P."),
    figure_count: int | None = typer.Option(None, "--figure-count", metavar="N",
                                               parser=INT, help="Figures for the first N queries (default 4)."),
    border: Border = typer.Option(Border.free, help="What lies outside the maps: 'free' (the paper's "
                                                    "convention) or 'obstacle' (obstacle distance, metrics, "
                                                    "geometric P, R(I), a P the model computes)."),
    hide: str | None = typer.Option(None, metavar="RATIO|LOW,HIGH",
                                       help="Partly observed maps: hide this share of each map's cells "
                                            "(seeded group masks, start and goal kept); plan on what is "
                                            "observed, score on the whole map (docs/observed.md)."),
    seed: int = typer.Option(39, parser=SEED, help="Seed of the --hide masks."),
    sensor: float | None = typer.Option(None, "--sensor", metavar="R", parser=REAL,
                                           help="With --hide: also drive every path, seeing R cells around "
                                                "the robot and replanning when a wall it sees blocks the plan; "
                                                "adds goal reached, driven length and replans."),
) -> None:
    """Compare planners on a map store, as the paper's tables (docs/results.md).

    Example:

    $ vikpath eval maps.h5 --probmap P.h5 --planners vikpath,astar --limit 100
    """
    from ..commands.startup import skip_numba_blas_probe

    skip_numba_blas_probe()
    from ..commands.evaluate import eval_command

    eval_command(inputs, split=split, probmap=probmap, model=model, planners=planners,
                 assignments=assignments, out=out, json_path=json_path, markdown=markdown,
                 latex=latex, shard=shard, merge_shards=merge, workers=workers, limit=limit,
                 paper=paper, title=title, progress=not quiet, echo=typer.echo,
                 figures=figures, figure_count=figure_count, border=border.value,
                 hide=share_range("--hide", hide), seed=seed, sensor=sensor)


@app.command()
@user_errors
def reconstruction(
    data: Path = typer.Argument(..., metavar="DATA.h5", help="Map store with the split to score."),
    models: list[Path] = typer.Argument(..., metavar="MODEL.pt...", help="Trained model files to compare."),
    split: str = typer.Option("val", help="Split to score (val: maps no model trained on)."),
    limit: int = typer.Option(0, parser=INT, help="Only the first N maps of the split (0: all)."),
    seed: int = typer.Option(39, parser=SEED, help="Seed of the masks of the masked protocol."),
    batch_size: int = typer.Option(128, parser=COUNT, help="Maps per forward pass."),
    threads: int = typer.Option(0, parser=INT, help="CPU threads for torch (0: torch's default)."),
    device: str = typer.Option("cpu", help="cpu or cuda."),
    markdown: Path | None = typer.Option(None, help="The table as Markdown."),
    json_path: Path | None = typer.Option(None, "--json", help="Settings and scores as JSON."),
    paper: str | None = typer.Option(None, help="Show the paper's Table 4 values: MP, BF or TMP."),
) -> None:
    """Score trained backbones on reconstructing R(I), as the paper's Table 4.

    Example (needs torch):

    $ vikpath reconstruction maps.h5 model.pt --limit 20
    """
    from ..evaluate.reconstruction import reconstruction_command
    from ..model.inference import require_torch

    require_torch("vikpath reconstruction")
    reconstruction_command(data, models, split=split, limit=limit, seed=seed, batch_size=batch_size,
                           threads=threads, device=device, markdown=markdown, json_path=json_path,
                           paper=paper, echo=typer.echo)


@app.command(name="train-baseline")
@user_errors
def train_baseline(
    kind: str = typer.Argument(..., metavar="sail|bbastar", help="Which learned baseline to train."),
    data: Path = typer.Argument(..., metavar="DATA.h5", help="Map store with a training split."),
    out: Path = typer.Option(..., help="Weights file to write (.pt)."),
    split: str = typer.Option("train", help="Split to train on."),
    tasks: int = typer.Option(1000, parser=INT, help="Tasks drawn (seeded) from the split."),
    epochs: int | None = typer.Option(None, parser=COUNT, help="Epochs (per round for sail); default: the trainer's."),
    seed: int = typer.Option(39, parser=SEED, help="Seed for sampling and initialisation."),
) -> None:
    """Train the SAIL-SL or BB-A* baseline for vikpath eval (docs/baselines.md).

    Example (needs torch):

    $ vikpath train-baseline bbastar maps.h5 --out bb.pt --tasks 50 --epochs 1
    """
    from ..commands.train_baseline import train_baseline_command
    from ..model.inference import require_torch

    require_torch("vikpath train-baseline")
    train_baseline_command(kind, data, out, split=split, n_tasks=tasks, seed=seed, epochs=epochs,
                           log=lambda line: typer.echo(line, err=True))


def main() -> None:
    """Console-script entry point."""
    app(prog_name="vikpath")


if __name__ == "__main__":
    sys.exit(main())
