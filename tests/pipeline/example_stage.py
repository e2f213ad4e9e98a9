"""The smallest stage, as the README's development section shows it: count the objects."""

from __future__ import annotations

from graspdata.objects.table import read_records
from graspdata.stage import Stage, StageContext, StageLine, StageStatus, StatusContext


def _run(ctx: StageContext) -> int:
    return len(read_records(ctx.workdir))


def _line(count: int, seconds: float) -> StageLine:
    return StageLine("inventory", seconds, f"{count} objects")


def _status(ctx: StatusContext) -> StageStatus:
    return StageStatus("inventory", "done", detail="nothing cached")


STAGE = Stage("inventory", _run, _line, _status)
