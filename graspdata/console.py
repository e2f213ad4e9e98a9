"""Shared rich consoles: ``console`` (stderr: progress, logs) and ``out`` (stdout: results).

Both print text as it is: markup is off, so a message that holds square brackets (a
config section such as ``[release]``, a path, an object name) is never eaten as rich
markup. Styled output goes through ``styled``, which styles its parts without parsing.
"""

from __future__ import annotations

from rich.console import Console
from rich.text import Text

console = Console(stderr=True, markup=False)
out = Console(markup=False)


def styled(label: str, style: str, rest: str = "") -> Text:
    """``label`` in ``style`` followed by ``rest``, both taken literally."""
    return Text.assemble((label, style), rest)
