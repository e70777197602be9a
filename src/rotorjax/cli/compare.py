"""``rotorjax compare``: a decoupled and a coupled run-up side by side (their
summary.json files), as a Markdown table and comparison.json."""

import json
from pathlib import Path
from typing import Annotated

import typer

from rotorjax.cli.application import fail
from rotorjax.cli.inputs import make_folder


def compare(
    decoupled: Annotated[Path, typer.Argument(
        help="output folder (or summary.json) of a --coupling decoupled run-up")],
    coupled: Annotated[Path, typer.Argument(
        help="output folder (or summary.json) of a --coupling coupled run-up")],
    out: Annotated[Path | None, typer.Option(
        help="write comparison.json and comparison.md into this folder")] = None,
) -> None:
    """Decoupled vs coupled: housing resonance peaks and rotor numbers side by side."""
    from rotorjax.analysis.coupling_comparison import compare_couplings, comparison_markdown

    summaries = []
    for name, path in (("DECOUPLED", decoupled), ("COUPLED", coupled)):
        file = path / "summary.json" if path.is_dir() else path
        if not file.is_file():
            fail(f"{name}: no summary.json at {path}")
        try:
            summary = json.loads(file.read_text())
        except (UnicodeDecodeError, json.JSONDecodeError) as error:
            fail(f"{name}: {file} is not a run-up summary (not JSON: {error})")
        if not isinstance(summary, dict):
            fail(f"{name}: {file} is not a run-up summary (not a JSON object)")
        summaries.append(summary)
    try:
        comparison = compare_couplings(*summaries)
        table = comparison_markdown(comparison)
    except (ValueError, KeyError, TypeError) as error:
        fail(f"cannot compare {decoupled} and {coupled}: {type(error).__name__}: {error}")
    if out is not None:
        make_folder(out)
        (out / "comparison.json").write_text(json.dumps(comparison, indent=2))
        (out / "comparison.md").write_text(table)
    typer.echo(table)
