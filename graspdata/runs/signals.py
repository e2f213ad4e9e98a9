"""Stopping a run cleanly: SIGTERM (job schedulers) and SIGINT (Ctrl-C) alike.

The command line turns SIGTERM into ``Interrupted``, a ``KeyboardInterrupt`` that names
its signal, so both signals unwind the same way: the runner logs where the run stopped,
the executor aborts its workers instead of waiting for their tasks, the workdir lock is
released, and the command exits with 128 + the signal's number and a message. What was
finished stays in the workdir, so rerunning the same command resumes from it.
"""

from __future__ import annotations

import signal
from types import FrameType


class Interrupted(KeyboardInterrupt):
    """The run was stopped by a signal."""

    def __init__(self, signum: int = signal.SIGINT) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def _raise_interrupted(signum: int, frame: FrameType | None) -> None:
    raise Interrupted(signum)


def stop_on_sigterm() -> None:
    """Make SIGTERM stop this process the way Ctrl-C does (``Interrupted``)."""
    signal.signal(signal.SIGTERM, _raise_interrupted)


def signal_of(error: BaseException) -> int:
    """The signal behind an interruption (SIGINT for a plain KeyboardInterrupt)."""
    return getattr(error, "signum", signal.SIGINT)


def interrupted_message(error: BaseException) -> str:
    """One line for the user: what stopped the run (and in which stage), how to resume."""
    name = signal.Signals(signal_of(error)).name
    stage = getattr(error, "stage", None)
    where = f" during stage {stage!r}" if stage else ""
    return (
        f"interrupted by {name}{where}; the workers were stopped and finished work is kept: "
        "rerun the same command to resume"
    )
