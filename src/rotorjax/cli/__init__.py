"""Command line interface: ``rotorjax <command>``. Each command is a thin wrapper that
builds a model from a preset, calls the library and writes files; no physics here.

The typer application, its global options, messages and exit codes are in
:mod:`rotorjax.cli.application`, the input handling the commands share (model, run
flags, output folder) in :mod:`rotorjax.cli.inputs`. Each command has its module:
``runup`` (with ``runup_summary``: summary.json and the figures), ``modal``,
``compare``, ``export``, ``listen`` and ``sweep``; they are registered on :data:`app`
here, in the order ``rotorjax --help`` lists them.

Exit codes (README "Exit codes"): 0 complete, 1 results could not be written (disk full),
2 bad input (one line "Error: ..."), 3 run stopped early (contact, max steps, step size
collapse, non-finite state), 130 interrupted (Ctrl-C; resume with --resume)."""

from rotorjax.cli import compare, export, listen, modal, runup, sweep
from rotorjax.cli.application import (
    EXIT_BAD_INPUT,
    EXIT_INTERRUPTED,
    EXIT_STOPPED,
    EXIT_WRITE_FAILED,
    app,
    fail,
    run_errors,
    say,
)
from rotorjax.cli.inputs import LOCK_FILE, ROTOR_PRESETS, check_run_flags
from rotorjax.cli.runup_summary import summary_and_figures as _summary_and_figures

app.command("run-up")(runup.run_up_command)
app.command()(modal.modal)
app.command()(compare.compare)
app.command("export")(export.export_command)
app.command()(listen.listen)
app.command("sweep")(sweep.sweep_command)

__all__ = ["EXIT_BAD_INPUT", "EXIT_INTERRUPTED", "EXIT_STOPPED", "EXIT_WRITE_FAILED",
           "LOCK_FILE", "ROTOR_PRESETS", "_summary_and_figures", "app", "check_run_flags",
           "fail", "run_errors", "say"]
