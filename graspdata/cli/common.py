"""Options and output helpers shared by every command."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import TYPE_CHECKING, Any

import typer

from graspdata.console import console, out, styled

if TYPE_CHECKING:
    from graspdata.config import PipelineConfig
    from graspdata.runs.summary import PipelineSummary

__all__ = [
    "console",
    "out",
    "fail",
    "error_text",
    "configure_logging",
    "refuse_release_output",
    "State",
]

WorkdirOption = typer.Option(
    Path("graspdata-work"),
    "--workdir",
    "-w",
    help="Working folder that holds every stage's outputs and caches.",
)
WorkersOption = typer.Option(
    None, "--workers", "-j", min=1, help="Parallel worker processes (default: all cores)."
)
ExecutorOption = typer.Option(
    "local",
    "--executor",
    help="Where per-object tasks run: local (process pool) or ray (needs the ray extra).",
)
PUBLISH_RELEASES_HELP = (
    "Folder to publish into: RELEASES/<name>/<version>. Default: the config's [release] "
    "dir (relative to the config file), else ./releases of the current folder."
)
AddressOption = typer.Option(
    None,
    "--address",
    help="Ray cluster to join (auto, HOST:PORT, ray://HOST:10001); default with --executor "
    "ray: start a local Ray instance of --workers CPUs.",
)


def check_executor_options(kind: str, address: str | None) -> None:
    """Refuse a bad ``--executor``/``--address`` before any work, in one line (exit 2)."""
    import importlib.util

    from graspdata.executors import EXECUTOR_KINDS

    if kind not in EXECUTOR_KINDS:
        raise fail(f"--executor {kind!r}: choose one of {', '.join(EXECUTOR_KINDS)}", code=2)
    if address is not None and kind != "ray":
        raise fail("--address applies to --executor ray only", code=2)
    if kind == "ray" and importlib.util.find_spec("ray") is None:
        raise fail("--executor ray needs Ray: pip install 'graspdata[ray]'", code=2)


def run_command(
    config: PipelineConfig,
    workdir: Path,
    workers: int | None = None,
    executor_kind: str = "local",
    address: str | None = None,
    **context: Any,
) -> PipelineSummary:
    """Run a command's stages through the runner, which takes the workdir lock, writes the
    run log and owns the executor; a busy workdir or a signal becomes a one-line error.

    ``context`` goes to ``run_pipeline`` (``stages``, ``releases_dir``, ``data_cards_dir``,
    ``chunk_size``, ``options``).
    """
    from graspdata.pipeline import run_pipeline
    from graspdata.runs.lock import WorkdirBusyError
    from graspdata.stage import StageInputError

    check_executor_options(executor_kind, address)
    try:
        return run_pipeline(
            config,
            workdir,
            workers=workers,
            executor_kind=executor_kind,
            show_progress=State.show_progress(),
            address=address,
            **context,
        )
    except WorkdirBusyError as error:
        raise fail(str(error)) from None
    except StageInputError as error:  # the workdir, config or a hand folder is wrong: one line
        raise fail(str(error), code=2) from None
    except PermissionError as error:  # a read-only workdir, releases or data cards folder
        raise fail(
            f"{error.filename}: not writable ({error.strerror}); the run writes its workdir, "
            "releases and data cards there: make it writable or choose another folder",
            code=2,
        ) from None
    except KeyboardInterrupt as error:  # Ctrl-C, or SIGTERM (graspdata.runs.signals)
        raise interrupted(error) from None


def run_stage_command(
    config: PipelineConfig,
    stage: str,
    workdir: Path,
    workers: int | None = None,
    executor_kind: str = "local",
    address: str | None = None,
    **context: Any,
) -> Any:
    """Run one stage as a single-stage command (``run_command``); returns its result."""
    if stage != "objects" and not Path(workdir).is_dir():
        raise fail(f"{workdir}: no such workdir (build objects into it first)", code=2)
    summary = run_command(
        config, workdir, workers, executor_kind, address, stages=[stage], **context
    )
    return summary.results[stage]


def interrupted(error: BaseException) -> typer.Exit:
    """Print why the run stopped and return the Exit (128 + the signal) to raise."""
    from graspdata.runs.signals import interrupted_message, signal_of

    return fail(interrupted_message(error), code=128 + signal_of(error))


class State:
    """Process-wide CLI settings from the top-level callback."""

    verbosity: int = 0  # -1 quiet, 0 normal, 1 verbose

    @classmethod
    def show_progress(cls) -> bool:
        return cls.verbosity >= 0


def configure_logging(verbosity: int) -> None:
    """Log level from --verbose/--quiet; rich formatting on the console."""
    from rich.logging import RichHandler

    State.verbosity = verbosity
    level = {-1: logging.WARNING, 0: logging.INFO, 1: logging.DEBUG}[verbosity]
    logging.basicConfig(
        level=level,
        format="%(message)s",
        handlers=[RichHandler(console=console, show_path=False, show_time=False)],
        force=True,
    )
    for noisy in ("OpenGL", "trimesh"):  # import-time chatter, not user information
        logging.getLogger(noisy).setLevel(logging.WARNING)


def fail(message: str, code: int = 1) -> typer.Exit:
    """Print a one-line error and return the Exit to raise."""
    console.print(styled("error:", "bold red", f" {message}"), highlight=False, soft_wrap=True)
    return typer.Exit(code)


def error_text(error: BaseException) -> str:
    """The message of ``error`` as written: a KeyError's own argument, not its repr
    (``str(KeyError("no grasp 'x'"))`` adds quotes around the whole message)."""
    if isinstance(error, KeyError) and error.args:
        return str(error.args[0])
    return str(error)


def refuse_release_output(path: Path) -> None:
    """Exit 2 when ``path`` (a command's output) lies inside a published release."""
    from graspdata.release.paths import release_containing

    release = release_containing(path)
    if release is not None:
        raise fail(
            f"{path}: inside the release {release}; a published release never changes, "
            "write the output elsewhere",
            code=2,
        )
