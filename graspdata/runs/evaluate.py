"""``graspdata.evaluate``: the evaluate stage through the runner, for a trainer's own loop."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from graspdata.atomic import atomic_path

if TYPE_CHECKING:
    import pyarrow as pa

    from graspdata.evaluation.stage import EvaluationReport

INPUTS_DIR = "inputs"


def _table_file(predictions: Any, out_dir: Path, name: str) -> tuple[Path, pa.Table, bytes]:
    """Where a table (Arrow or pandas) is written in ``out_dir``, the table, its bytes.

    A table's file is ``inputs/<content hash>/<name>.parquet``: the method takes the file's
    name when the table has no ``method`` column, as for any file.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = predictions if isinstance(predictions, pa.Table) else pa.Table.from_pandas(predictions)
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink)
    data = sink.getvalue().to_pybytes()
    path = out_dir / INPUTS_DIR / hashlib.sha256(data).hexdigest()[:16] / f"{name}.parquet"
    return path, table, data


def evaluation_stages(out_dir: Path) -> list[str] | None:
    """``None`` (run the evaluate-only config as a whole, recording it for ``graspdata
    status``) for a fresh output folder; ``["evaluate"]`` when ``out_dir`` is another
    pipeline's workdir, whose recorded config must stay that pipeline's."""
    from graspdata.workdir import RESOLVED_CONFIG

    resolved = Path(out_dir) / RESOLVED_CONFIG
    if resolved.is_file() and not _is_evaluation(resolved):
        return ["evaluate"]
    return None


def _is_evaluation(resolved: Path) -> bool:
    try:
        stages = json.loads(resolved.read_text())["pipeline"]["stages"]
    except (OSError, ValueError, KeyError, TypeError):
        return False
    return stages == ["evaluate"]


def evaluate(
    predictions: str | Path | pa.Table | Sequence[str | Path | pa.Table],
    objects: str | Path,
    out: str | Path,
    *,
    methods: Sequence[str] | None = None,
    workers: int | None = None,
    executor: str = "local",
    address: str | None = None,
    show_progress: bool = False,
    **settings: Any,
) -> EvaluationReport:
    """Evaluate generated grasps against a release or workdir's objects into ``out``.

    ``predictions`` is one or more Parquet/npz/h5 paths or Arrow/pandas tables (one
    method each, or a ``method`` column); ``settings`` are further ``[evaluate]`` fields
    (``squeeze_margin_rad``, ``penetration``, …). Runs through the stage runner: the
    local pool (or Ray with ``executor="ray"``), the lock and run log in ``out``, and
    cached per (method, object), so calling it again with the same inputs simulates
    nothing twice.
    """
    from graspdata.config import parse_config
    from graspdata.evaluation.stage import check_inputs
    from graspdata.pipeline import run_pipeline

    out_dir = Path(out).resolve()
    given = (
        [predictions]
        if not isinstance(predictions, Sequence) or isinstance(predictions, str | Path)
        else list(predictions)
    )
    names = ["predictions"] if len(given) == 1 else [f"predictions_{i}" for i in range(len(given))]
    paths, unwritten = [], {}
    for p, name in zip(given, names, strict=True):
        if isinstance(p, str | Path):
            paths.append(str(Path(p).resolve()))
            continue
        path, table, data = _table_file(p, out_dir, name)
        paths.append(str(path))
        unwritten[path] = (table, data)
    section: dict[str, Any] = {"predictions": paths, "objects": str(Path(objects).resolve())}
    if methods is not None:
        section["methods"] = list(methods)
    section.update(settings)
    config = parse_config(
        {"pipeline": {"name": "evaluate", "stages": ["evaluate"]}, "evaluate": section},
        origin="graspdata.evaluate",
    )
    assert config.evaluate is not None
    # bad input is refused before out_dir is made; the tables are written once accepted
    check_inputs(config.evaluate, out_dir, {path: t for path, (t, _) in unwritten.items()})
    for path, (_, data) in unwritten.items():
        if not path.is_file():
            with atomic_path(path) as tmp:
                tmp.write_bytes(data)
    summary = run_pipeline(
        config,
        out_dir,
        workers=workers,
        executor_kind=executor,
        show_progress=show_progress,
        data_cards_dir=None,
        address=address,
        stages=evaluation_stages(out_dir),
    )
    report = summary.results["evaluate"]
    if report.failures:
        listed = "; ".join(f"{k}: {v}" for k, v in sorted(report.failures.items())[:3])
        raise RuntimeError(
            f"{len(report.failures)} evaluation tasks failed ({listed}); rerun resumes"
        )
    return report
