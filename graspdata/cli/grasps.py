"""``graspdata sample``, ``simulate`` and ``replay``: grasp candidates and their trials."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING

import typer

from graspdata.cli.common import (
    AddressOption,
    ExecutorOption,
    WorkdirOption,
    WorkersOption,
    error_text,
    fail,
    out,
    refuse_release_output,
    run_stage_command,
)

if TYPE_CHECKING:
    from graspdata.release.replay import GraspSource


def _parse_overrides(pairs: list[str]) -> dict[str, object]:
    """``key=value`` pairs (values parsed as JSON when they can be) into a dict."""
    overrides: dict[str, object] = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key:
            raise ValueError(f"--set expects key=value, got {pair!r}")
        try:
            overrides[key] = json.loads(value)
        except json.JSONDecodeError:
            overrides[key] = value
    return overrides


def sample(
    workdir: Path = WorkdirOption,
    candidates: int = typer.Option(300, "--candidates", "-n", min=1, help="Candidates per object."),
    seed: int = typer.Option(0, "--seed", min=0, help="Sampling seed."),
    hand: str = typer.Option(
        "dlr_hit_2", "--hand", help="Hand model (graspdata.hands: dlr_hit_2, shadow)."
    ),
    settings: list[str] = typer.Option(
        [], "--set", help="Sampler setting key=value (e.g. aim_offset_m=0.08); repeatable."
    ),
    workers: int | None = WorkersOption,
    executor_kind: str = ExecutorOption,
    address: str | None = AddressOption,
) -> None:
    """Sample grasp candidates for every usable object of WORKDIR (cached per object)."""
    from graspdata.config import ConfigError, parse_config

    try:
        values = {"candidates_per_object": candidates, "hand": hand, **_parse_overrides(settings)}
        config = parse_config(
            {"pipeline": {"name": "sample", "seed": seed, "stages": ["sample"]}, "sample": values},
            origin="command line",
        )
    except (ValueError, ConfigError) as error:
        raise fail(str(error).splitlines()[0], code=2) from None
    summary = run_stage_command(config, "sample", workdir, workers, executor_kind, address)
    free = sum(o.n_collision_free for o in summary.outcomes)
    out.print(
        f"{summary.n_candidates} candidates on {len(summary.outcomes)} objects "
        f"({free} collision-free pre-grasps) in {summary.seconds:.1f} s",
        soft_wrap=True,
        highlight=False,
    )
    if summary.failures:
        raise fail(f"sampling failed for {len(summary.failures)} object(s): {summary.failures}")


def _candidates_hand(workdir: Path, hand: str | None) -> str:
    """The hand to simulate: ``hand`` if given, else the one the candidates name."""
    from graspdata.hands import DEFAULT_HAND
    from graspdata.workdir import candidates_hands

    sampled = candidates_hands(workdir)
    if hand is not None and sampled - {hand}:
        raise fail(f"--hand {hand}: the candidates of {workdir} were sampled for {sorted(sampled)}")
    if hand is not None:
        return hand
    if len(sampled) > 1:
        raise fail(f"the candidates of {workdir} mix hands {sorted(sampled)}; resample")
    return sampled.pop() if sampled else DEFAULT_HAND


def simulate(
    workdir: Path = WorkdirOption,
    hand: str | None = typer.Option(
        None,
        "--hand",
        help="Hand model; default: the hand WORKDIR's candidates were sampled for.",
    ),
    settings: list[str] = typer.Option(
        [], "--set", help="Trial parameter key=value (e.g. timestep_s=0.004); repeatable."
    ),
    penetration: bool = typer.Option(True, help="Measure penetration depth and volume."),
    audit: int = typer.Option(
        0,
        "--audit",
        min=0,
        help="Re-run N random trials at half the timestep and hold N random successes with "
        "the hand fixed (1 s, palm down and up); report agreement.",
    ),
    workers: int | None = WorkersOption,
    executor_kind: str = ExecutorOption,
    address: str | None = AddressOption,
) -> None:
    """Validate every candidate of WORKDIR in MuJoCo (cached per object)."""
    from graspdata.config import ConfigError, parse_config
    from graspdata.sim.audit import format_audit, format_hold_audit
    from graspdata.sim.stage import format_success_by_family, success_by_family

    try:
        params = _parse_overrides(settings)
    except ValueError as error:
        raise fail(str(error), code=2) from None
    data = {
        "pipeline": {"name": "simulate", "stages": ["simulate"]},
        "sample": {"hand": _candidates_hand(workdir, hand)},
        "simulate": {"params": params, "penetration": penetration, "audit_trials": audit},
    }
    try:
        config = parse_config(data, origin="command line")
    except (ValueError, ConfigError) as error:
        raise fail(f"simulate: {str(error).splitlines()[-1].strip()}", code=2) from None
    summary = run_stage_command(config, "simulate", workdir, workers, executor_kind, address)
    rate = summary.n_success / summary.n_trials if summary.n_trials else 0.0
    out.print(
        f"{summary.n_trials} trials on {len(summary.outcomes)} objects: {summary.n_success} "
        f"successful ({100 * rate:.1f} %) in {summary.seconds:.1f} s",
        soft_wrap=True,
        highlight=False,
    )
    ran = {outcome.object_id for outcome in summary.outcomes}
    by_family = format_success_by_family(success_by_family(workdir, ran))
    out.print(f"success by family: {by_family}", soft_wrap=True, highlight=False)
    if summary.audit is not None:
        out.print(format_audit(summary.audit), soft_wrap=True, highlight=False)
        out.print(format_hold_audit(summary.audit["hold"]), soft_wrap=True, highlight=False)
    if summary.failures:
        raise fail(f"simulation failed for {len(summary.failures)} object(s): {summary.failures}")


def _find_grasp(path: Path, grasp_id: str) -> GraspSource:
    """The grasp ``grasp_id`` in the workdir or release ``path``; a one-line error (exit 2)
    when the folder does not exist or does not hold the grasp."""
    from graspdata.release import layout
    from graspdata.release.reader import open_release
    from graspdata.release.replay import find_grasp, object_id_of

    is_release = (path / layout.MANIFEST).is_file()
    if not is_release and not path.is_dir():
        raise fail(f"{path}: no such workdir or release", code=2)
    try:
        return find_grasp(path, grasp_id)
    except KeyError as error:
        message = error_text(error)
        opened = open_release(path) if is_release else None
        # the hint is for an object that is released, without this (failed) trial
        released = opened is not None and object_id_of(grasp_id) in opened.manifest.experience_order
        if opened is not None and released and not opened.includes_failures:
            message += (
                "; this release holds successful grasps only: failed trials are not "
                "released, they are in the trials of the workdir it was built from "
                f"(graspdata replay WORKDIR {grasp_id})"
            )
        raise fail(message, code=2) from None
    except (FileNotFoundError, ValueError) as error:
        raise fail(error_text(error), code=2) from None


def replay(
    path: Path = typer.Argument(..., help="A workdir (or a release) holding the grasp."),
    grasp_id: str = typer.Argument(..., help="The grasp id, <object_id>-<index>."),
) -> None:
    """Re-simulate one grasp from the files alone; exit 0 only if it reproduces."""
    from graspdata.release.replay import replay

    found = _find_grasp(path, grasp_id)
    try:
        report = replay(found)
    except (FileNotFoundError, KeyError, ValueError) as error:
        raise fail(error_text(error), code=2) from None
    out.print_json(json.dumps({"stored": report.stored, "replayed": report.replayed}))
    if not report.reproduced:
        raise fail(f"{grasp_id} did not reproduce")
    out.print(f"{grasp_id} reproduced", highlight=False)


show_app = typer.Typer(rich_markup_mode=None, help="Pictures of grasps for a person to look at.")


@show_app.command("grasp")
def show_grasp(
    grasp_id: str = typer.Argument(..., help="The grasp id, <object_id>-<index>."),
    png: Path = typer.Option(..., "--png", help="PNG file to write."),
    source: Path = typer.Option(
        Path("graspdata-work"), "--from", "-w", help="The workdir or release holding the grasp."
    ),
    pregrasp: bool = typer.Option(False, "--pregrasp", help="Draw the pre-grasp, not the grasp."),
) -> None:
    """Render the hand on the object at a recorded grasp (three views)."""
    from graspdata.hands import get_hand
    from graspdata.hands.spec import load_hand_spec
    from graspdata.sim.render import render_grasp_png

    refuse_release_output(png)
    found = _find_grasp(source, grasp_id)
    record = found.record
    prefix = "pregrasp_" if pregrasp or record["wrist_translation"] is None else ""
    hand = load_hand_spec(found.hand_dir) if found.hand_dir else get_hand(record["hand_name"])
    render_grasp_png(
        hand,
        found.object_dir,
        record[f"{prefix}wrist_translation"],
        record[f"{prefix}wrist_quaternion_wxyz"],
        record[f"{prefix}joint_angles"],
        png,
    )
    label = "success" if record["success"] else record["failure_reason"]
    what = "pre-grasp" if prefix else "settled grasp"
    out.print(f"wrote {png} ({what} of {grasp_id}: {label})", highlight=False)


def register(app: typer.Typer) -> None:
    """Add these commands to the top-level app."""
    app.command()(sample)
    app.command()(simulate)
    app.command()(replay)
    app.add_typer(show_app, name="show")
