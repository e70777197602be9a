"""The ``rotorjax`` typer application: its global options, messages and exit codes.

rotorjax.cli registers the command of each command module (runup, modal, ...) on
:data:`app`; :func:`fail` and :func:`run_errors` turn errors into one line and an exit
code (README, "Exit codes"): 0 complete, 1 results could not be written (disk full),
2 bad input (one line "Error: ..."), 3 run stopped early (contact, max steps, step size
collapse, non-finite state), 130 interrupted (Ctrl-C; resume with --resume).
"""

import contextlib
from typing import Annotated

import typer

# Plain (not rich) error output: every user error is the one line "Error: ..." after usage.
app = typer.Typer(add_completion=False, no_args_is_help=True, rich_markup_mode=None,
                  pretty_exceptions_enable=False,
                  help="rotorjax: differentiable nonlinear rotordynamics of turbochargers.")

EXIT_WRITE_FAILED, EXIT_BAD_INPUT, EXIT_STOPPED, EXIT_INTERRUPTED = 1, 2, 3, 130
_OUTPUT = {"quiet": False}


def is_quiet() -> bool:
    """Whether ``rotorjax --quiet`` was given."""
    return _OUTPUT["quiet"]


def say(message: str) -> None:
    """A progress or result message on stderr, unless ``rotorjax --quiet`` (errors and stop
    messages are printed either way)."""
    if not _OUTPUT["quiet"]:
        typer.echo(message, err=True)


@app.callback()
def main(
    compile_cache: Annotated[bool, typer.Option(
        help="keep compiled solves between runs (JAX's persistent cache in "
             "ROTORJAX_CACHE_DIR, default ~/.cache/rotorjax/jax)")] = True,
    quiet: Annotated[bool, typer.Option(
        "--quiet", "-q", help="print nothing but errors and stop messages (no progress bar, "
                              "no step messages)")] = False,
) -> None:
    """rotorjax command line."""
    _OUTPUT["quiet"] = quiet
    if compile_cache:
        from rotorjax._runtime import enable_compilation_cache

        try:
            enable_compilation_cache()
        except OSError as error:  # an unwritable cache folder only costs compile time
            say(f"Warning: compilation cache off ({error})")


def fail(message: str, code: int = EXIT_BAD_INPUT):
    """End the command with the one line ``Error: message`` and exit ``code``."""
    typer.echo(f"Error: {message}", err=True)
    raise typer.Exit(code)


@contextlib.contextmanager
def run_errors(resume: bool, continue_with: str):
    """A run's errors as one line and their exit code (README, "Exit codes"): Ctrl-C
    (130, where it stopped and ``continue_with``), a refused run or a locked output (2),
    a failed write (1, free space then ``continue_with``)."""
    from rotorjax.dynamics.recorder import RecorderError
    from rotorjax.dynamics.runup import RunUpError, RunUpInterrupted
    from rotorjax.io.lock import LockedError

    try:
        yield
    except RunUpInterrupted as stop:
        typer.echo(f"{stop.message}; continue with: {continue_with}", err=True)
        raise typer.Exit(EXIT_INTERRUPTED) from None
    except (RunUpError, LockedError) as error:
        fail(f"--resume: {error}" if resume else str(error))
    except RecorderError as error:
        fail(f"{error}; free space, then continue with: {continue_with}", EXIT_WRITE_FAILED)
