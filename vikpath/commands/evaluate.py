"""What ``vikpath eval`` does with its options: run (or merge shards), write
the requested files, print the table. The CLI only parses."""

from __future__ import annotations

from pathlib import Path

from ..baselines.planners import PLANNERS, parse_overrides, parse_planner_list
from ..core.errors import InputError
from ..evaluate.aggregate import summarize
from ..evaluate.figures import check_figure_options, write_figures
from ..evaluate.paper import ALL_TABLES
from ..evaluate.results_file import merge, read_csv, write_csv, write_json
from ..evaluate.runner import EvaluationResult, ShardSpec, run_evaluation
from ..evaluate.tables import latex_table, markdown_table, terminal_table
from ..io.store import atomic_path, check_writable


def eval_command(inputs: list[str], *, split: str, probmap: str | None, model: str | None,
                 planners: str, assignments: list[str], out: Path | None, json_path: Path | None,
                 markdown: Path | None, latex: Path | None, shard: str | None, merge_shards: bool,
                 workers: int | None, limit: int | None, paper: str | None, title: str,
                 progress: bool, echo, figures: Path | None = None,
                 figure_count: int | None = None, border: str = "free", hide: tuple | None = None,
                 seed: int = 39, sensor: float | None = None) -> EvaluationResult:
    n_figures = check_figure_options(figures, figure_count, merging=merge_shards)
    for target in (out, json_path, markdown, latex):  # found now, not after the whole run
        if target is not None:
            check_writable(target)
    if paper is not None and paper not in ALL_TABLES:
        raise InputError(f"unknown --paper {paper!r} (known: {', '.join(ALL_TABLES)})")
    if workers is not None and workers < 1:
        raise InputError(f"--workers must be >= 1, got {workers}")
    if merge_shards:
        if hide is not None or sensor is not None:
            raise InputError("--hide and --sensor apply when running; the shards record their own")
        if shard is not None:
            raise InputError("--merge combines shard CSVs; it takes no --shard")
        result = merge([read_csv(path) for path in inputs], inputs)
        if planners != "all":  # re-tabulate a subset, e.g. the ablation's four columns
            keep = [name for name in parse_planner_list(planners) if name in result.settings["planners"]]
            if not keep:
                raise InputError(f"--planners {planners!r}: none of them is in the shards")
            result.rows = [row for row in result.rows if row["planner"] in keep]
            result.settings["planners"] = {k: result.settings["planners"][k] for k in keep}
    else:
        if len(inputs) != 1:
            raise InputError(f"expected one DATA.h5, got {len(inputs)} arguments "
                             "(use --merge to combine shard CSVs)")
        data = inputs[0]
        if not Path(data).is_file():
            raise InputError(f"no such file: {data}")
        names = parse_planner_list(planners)
        explicit = {part.strip() for part in planners.split(",") if part.strip() in PLANNERS}
        result = run_evaluation(
            data, split=split, planner_names=names, explicit_names=explicit,
            overrides=parse_overrides(assignments), probmap_path=probmap,
            model_path=None if model in (None, "bundled") else model, use_model=model is not None,
            shard=None if shard is None else ShardSpec.parse(shard), workers=workers,
            limit=limit, progress=progress, figure_count=n_figures, border=border, hide=hide, seed=seed,
            sensor=sensor)
    for warning in result.warnings:
        echo(f"vikpath eval: {warning}", err=True)

    summary = summarize(result.rows)
    if out is not None:
        write_csv(result, out)
    if json_path is not None:
        write_json(result, json_path)
    if markdown is not None:
        _write_text(markdown, markdown_table(summary, result.settings, title, paper))
    if latex is not None:
        _write_text(latex, latex_table(summary, result.settings, title, paper))
    if figures is not None:
        written = write_figures(result.figure_queries, figures, result.settings)
        echo(f"vikpath eval: wrote {len(written)} figure(s) to {figures}", err=True)

    from rich.console import Console

    console = Console()
    if not console.is_terminal:  # a file or pipe: do not squeeze the table into 80 columns
        console = Console(width=240)
    console.print(terminal_table(summary, title or _default_title(result), paper))
    p = result.settings["learned_p"]
    console.print(f"learned P: {p.get('source')} {p.get('file') or ''}".rstrip()
                  + f"; obstacle cost measured on the {result.settings['cost_metric_p']} P"
                  + (f"; P inference {p['p_inference_ms_per_map']:.2f} ms/map (not in the latency)"
                     if p.get("p_inference_ms_per_map") else ""))
    return result


def _default_title(result: EvaluationResult) -> str:
    s = result.settings
    shard = f", shard {s['shard']}" if s.get("shard") else ""
    return f"{Path(s['data']).name} [{s['split']}], {s['n_tasks']} queries{shard}"


def _write_text(path: Path, text: str) -> None:
    with atomic_path(path) as tmp:
        Path(tmp).write_text(text)
