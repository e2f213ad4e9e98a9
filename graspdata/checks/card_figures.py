"""``card-figures``: what a release's data card states about it is what its manifest says.

Every figure in ``data_card.md`` is rendered from the release being published (its
manifest, its tables and, for a grasp release, the statistics of the run), so each one
has a single right value, and a card edited by hand, or left from an earlier build of
another size, states another. The card is not regenerated and compared whole: a grasp
card also states figures of trials the release does not hold (the failure reasons of
unreleased failures, of which only the total can be held to the release: a ``total``
statement), and the prose of every kind's card may change between graspdata
versions while a published release, and its card, stays as it is. So each kind names the
statements its card makes (:class:`Stated`: a pattern whose groups are the figures, and
the values the manifest gives them) and each statement the card makes must have the
manifest's figures; a statement the card does not make (another version's wording) is
not checked.
"""

from __future__ import annotations

import re
from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from graspdata.checks.report import CheckReport
from graspdata.release.datacard import size_category

CHECK = (
    "card-figures",
    "the figures data_card.md states (name, version, counts, …) are the manifest's",
)
_HEADING = re.compile(r"^#{1,3} ", re.M)


@dataclass(frozen=True)
class Stated:
    """One statement of a card: ``pattern`` (a regular expression over its lines) holds the
    figures as groups; ``expected`` are the manifest's, as the card writes them.

    ``section``, a heading line, limits the search to that section (up to the next heading);
    ``table``, a table's header row, to that table's rows (another table's rows may start
    with the same cell: an object family named ``test``). With ``every``, ``pattern`` is a
    row matched as often as the table has it: when the table is in the card, its rows must
    be ``expected`` (a list). With ``total`` (what the sum is, for the message), ``pattern``
    is every row of the table and the rows' last figures sum to ``expected``'s one figure:
    a table whose rows the release cannot give one by one (the failure reasons of trials it
    does not hold) but whose sum it can.
    """

    what: str
    pattern: str
    expected: tuple[Any, ...] | list[tuple[Any, ...]]
    section: str | None = None
    table: str | None = None
    every: bool = False
    total: str | None = None


def _as_text(values: Iterable[Any]) -> tuple[str, ...]:
    return tuple(str(value) for value in values)


def _shown(values: Sequence[str]) -> str:
    return values[0] if len(values) == 1 else "(" + ", ".join(values) + ")"


def _section(text: str, heading: str) -> str | None:
    match = re.search(rf"^{re.escape(heading)}$", text, re.M)
    if match is None:
        return None
    following = _HEADING.search(text, match.end())
    return text[match.end() : following.start() if following else len(text)]


def _table(text: str, header: str) -> str | None:
    """The rows of the table whose header row is ``header`` (the lines after it that
    start with ``|``, its separator row included), or None when the card has no such table."""
    match = re.search(rf"^{re.escape(header)}\n((?:\|.*(?:\n|$))*)", text, re.M)
    return None if match is None else match.group(1)


def _check_statement(text: str, stated: Stated, file: str, report: CheckReport) -> None:
    where = text if stated.section is None else _section(text, stated.section)
    if where is not None and stated.table is not None:
        where = _table(where, stated.table)
    if where is None:
        return
    within = f" (section {stated.section!r})" if stated.section else ""
    if stated.total is not None:
        _check_total(where, stated, within, file, report)
        return
    if stated.every:
        found = Counter(_as_text(m.groups()) for m in re.finditer(stated.pattern, where, re.M))
        expected = Counter(_as_text(row) for row in stated.expected)
        if found != expected:
            extra = ", ".join(_shown(row) for row in sorted((found - expected).elements()))
            lacking = ", ".join(_shown(row) for row in sorted((expected - found).elements()))
            parts = [f"rows {extra} the manifest does not give"] if extra else []
            parts += [f"lacks the manifest's {lacking}"] if lacking else []
            report.add(CHECK[0], file, f"{stated.what}{within}: " + "; ".join(parts))
        return
    match = re.search(stated.pattern, where, re.M)
    if match is None or any(value is None for value in stated.expected):
        return  # not stated, or a figure the manifest does not hold (an older format)
    found = _as_text(match.groups())
    expected = _as_text(stated.expected)  # type: ignore[arg-type]
    if found != expected:
        message = (
            f"{stated.what}{within}: the card states {_shown(found)}, the manifest "
            f"{_shown(expected)}"
        )
        report.add(CHECK[0], file, message)


_SEPARATOR_ROW = re.compile(r"^\|(?:\s*:?-+:?\s*\|)+$")


def _check_total(where: str, stated: Stated, within: str, file: str, report: CheckReport) -> None:
    """A ``total`` statement: every row of the table matches, and their sum is expected."""
    (expected,) = stated.expected
    if expected is None:
        return  # a figure the release does not hold
    rows = [line for line in where.splitlines() if line and not _SEPARATOR_ROW.match(line)]
    found = 0
    for row in rows:
        match = re.match(stated.pattern, row)
        if match is None:
            report.add(CHECK[0], file, f"{stated.what}{within}: row {row!r} is not one it sums")
            return
        found += int(match.groups()[-1])
    if found != expected:
        message = f"{stated.what}{within}: its rows sum to {found}, {stated.total} {expected}"
        report.add(CHECK[0], file, message)


def check_card_figures(
    root: Path, file: str, statements: Iterable[Stated], report: CheckReport
) -> None:
    """Every statement the card ``file`` makes holds the manifest's figures; a release
    without its card is the data-card check's to name."""
    path = root / file
    if not path.is_file():
        return
    text = path.read_text()
    for stated in statements:
        _check_statement(text, stated, file, report)


def section_license(manifest: Mapping[str, Any], section: str) -> str | None:
    """The license the recorded ``pipeline_config`` gives the card (its ``section``'s)."""
    config = manifest.get("pipeline_config")
    block = config.get(section) if isinstance(config, dict) else None
    value = block.get("license") if isinstance(block, dict) else None
    return value if isinstance(value, str) else None


def identity_statements(
    manifest: Mapping[str, Any], records: int, license_section: str
) -> list[Stated]:
    """What every kind's card states first: its title, its front matter."""
    name, version = manifest.get("name"), manifest.get("version")
    statements = [
        Stated("title", r"^# (\S+) (\S+)$", (name, version)),
        Stated("front matter pretty_name", r'^pretty_name: "(\S+) (\S+?): ', (name, version)),
        Stated(
            "front matter size_categories",
            r"^size_categories:\n- (\S+)$",
            (size_category(records),),
        ),
    ]
    license_id = section_license(manifest, license_section)
    if license_id is not None:
        statements.append(
            Stated(
                f"front matter license (pipeline_config.{license_section}.license)",
                r'^license: "([^"]*)"$',
                (license_id,),
            )
        )
    return statements
