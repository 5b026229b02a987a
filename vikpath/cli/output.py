"""What the command line writes: a plan's answer as JSON, CSV or text, and
the progress bars of the long commands."""

from __future__ import annotations

import typer

from ..io import strict_json
from .options import EXIT_NO_PATH, OutputFormat


def model_progress(*fields: str):
    """A rich progress bar for the model commands (loss / throughput / ETA)."""
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    extra = [TextColumn(f"{name} {{task.fields[{key}]:{fmt}}}") for name, key, fmt in
             (("loss", "loss", ".4f"), ("maps/s", "rate", ".0f")) if key in fields]
    return Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), *extra,
                    TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn(), transient=False)



def write_plan_report(report, output_format: OutputFormat) -> None:
    """``vikpath plan``'s answer on stdout (JSON, or the path as CSV or text
    lines), and exit 1 with a word on stderr when there is no path."""
    result = report.result
    if output_format is OutputFormat.json:
        typer.echo(strict_json.dumps(report.to_dict()))
    elif result.found:
        if output_format is OutputFormat.csv:
            typer.echo(report.csv_header())
        typer.echo("\n".join(report.path_lines()))
    if not result.found:
        if output_format is not OutputFormat.json:
            typer.echo("vikpath: no path between start and goal", err=True)
        raise typer.Exit(EXIT_NO_PATH)
