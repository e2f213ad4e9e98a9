"""One publish path for every release kind: stage, build, check, rename, confirm, copy the card.

A kind supplies only its build step (:data:`BuildStep`): it writes its files into the
staging folder and returns its manifest (without the file list) and its data card.
Everything else is the same for grasps, visual-tactile trials and Cornell benchmarks:

1. the release is built in a hidden staging folder beside ``RELEASES/<name>/<version>``;
2. ``data_card.md`` is written, then ``manifest.json`` with the sha256 and size of every
   other file (sorted keys, no timestamp: the same inputs give the same bytes);
3. when the version is already published, identical content (the same manifest bytes,
   every file with the hash and size it lists) is an idempotent success and the build is
   discarded; different content is a ``ReleaseExistsError``: a published version never
   changes;
4. otherwise the full ``graspdata check`` runs on the staged folder and only a release
   that passes is renamed into place (a reader sees no release or a whole one);
5. the data card is copied to ``data_cards/<name>.md`` with its plot links rewritten.
"""

from __future__ import annotations

import logging
import os
import shutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from graspdata.atomic import (
    remove_stale_staging,
    sha256_bytes,
    sha256_file,
    staging_dir,
    write_bytes_atomic,
)
from graspdata.release import layout
from graspdata.release.manifest import list_files, manifest_bytes, release_symlinks

log = logging.getLogger(__name__)


class ReleaseError(RuntimeError):
    """A release that cannot be written; the message is one line naming the path."""


class ReleaseExistsError(ReleaseError):
    """The target version is already published (published versions are immutable)."""


@dataclass(frozen=True)
class BuiltRelease:
    """What a kind's build step produced in the staging folder.

    ``manifest`` is the kind's manifest without ``files``; ``render_card(prefix)`` is its
    data card with every plot link prefixed by ``prefix`` ("" inside the release).
    """

    manifest: dict[str, Any]
    render_card: Callable[[str], str]


BuildStep = Callable[[Path], BuiltRelease]


@dataclass(frozen=True)
class PublishedRelease:
    """Where a release was published, its content hash and its manifest."""

    path: Path
    content_sha256: str
    manifest: dict[str, Any]
    data_card_copy: Path | None
    already_published: bool  # the version existed with exactly these bytes


def publication_state(already_published: bool) -> str:
    """How a stage's summary line says what publishing did."""
    return "already published, identical" if already_published else "published"


def publish_release(
    target: Path,
    build: BuildStep,
    data_cards_dir: Path | None = None,
    verify: bool = True,
    new_version_hint: str = "publish under a new version",
) -> PublishedRelease:
    """Build a release with ``build`` and publish it as ``target`` (see the module doc)."""
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_staging(target.parent)  # every version's, not only this one's
    staged = staging_dir(target.parent, target.name)
    try:
        built = build(staged)
        (staged / layout.DATA_CARD).write_text(built.render_card(""))
        manifest = {**built.manifest, "files": list_files(staged)}
        data = manifest_bytes(manifest)
        (staged / layout.MANIFEST).write_bytes(data)
        already_published = _publish_or_confirm(staged, target, verify, new_version_hint)
    except BaseException:
        shutil.rmtree(staged, ignore_errors=True)
        raise
    copy = None
    if data_cards_dir is not None:
        copy = layout.data_card_copy_path(data_cards_dir, target.parent.name)
        prefix = Path(os.path.relpath(target, copy.parent)).as_posix() + "/"
        write_bytes_atomic(copy, built.render_card(prefix).encode())
    content_sha256 = sha256_bytes(data)
    kind, state = manifest.get("kind", "release"), publication_state(already_published)
    log.info("%s release %s: %s (sha256 %s)", kind, state, target, content_sha256)
    return PublishedRelease(target, content_sha256, manifest, copy, already_published)


def _publish_or_confirm(staged: Path, target: Path, verify: bool, hint: str) -> bool:
    """Rename ``staged`` to ``target``, or confirm that ``target`` is identical (True)."""
    if target.exists():
        if not same_as_published(staged, target):
            built = sha256_bytes((staged / layout.MANIFEST).read_bytes())
            published = target / layout.MANIFEST
            same_manifest = published.is_file() and sha256_file(published) == built
            detail = (
                "its manifest is this build's, but its files no longer match that manifest "
                "(changed after publishing: see graspdata check)"
                if same_manifest
                else f"published manifest sha256 "
                f"{sha256_file(published)[:12] if published.is_file() else 'missing'}, "
                f"this build's {built[:12]}"
            )
            raise ReleaseExistsError(
                f"{target}: version {target.name} is already published with different "
                f"content ({detail}) and is immutable; {hint}"
            )
        shutil.rmtree(staged)
        return True
    if verify:
        _verify(staged, target)
    try:
        if target.exists():  # published by another run while this one was checked
            raise FileExistsError(target)
        os.rename(staged, target)
    except OSError:  # the other run won the race: identical content is still a success
        if not target.exists():
            raise
        return _publish_or_confirm(staged, target, verify=False, hint=hint)
    return False


def _verify(staged: Path, target: Path) -> None:
    """The full ``graspdata check`` of the staged release; nothing is published on a problem."""
    from graspdata.checks import check_release

    report = check_release(staged)
    if not report.ok:
        lines = "; ".join(str(p) for p in report.problems[:5])
        raise ReleaseError(
            f"{target}: the built release fails its checks, nothing published: {lines}"
        )


def same_as_published(built: Path, target: Path) -> bool:
    """Whether ``target`` holds exactly the release just built in ``built``: the same
    manifest bytes and every file on disk with the sha256 and size it lists."""
    published = Path(target) / layout.MANIFEST
    if not published.is_file():
        return False
    if published.read_bytes() != (Path(built) / layout.MANIFEST).read_bytes():
        return False
    if release_symlinks(target):  # a tampered release: never "identical"
        return False
    return list_files(target) == list_files(built)
