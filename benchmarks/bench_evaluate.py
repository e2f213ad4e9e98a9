"""Evaluation benchmark: evaluated grasps per second per core, against the same trials bare.

    python benchmarks/bench_evaluate.py [--quick] [--objects 6] [--candidates 120] [--repeats 3]

Workload: YCB-like objects from the real object stage, candidates from the real sampler
(as ``bench_sim.py``). Their trials give the "generated" grasps: every settled grasp
(wrist pose and θ, successes and failures) becomes a prediction row, written to Parquet.
One process, one thread (the inline executor): every rate is per core, CPU time.

Per repeat, three timings alternate (so machine load affects all):

- *simulate*: the sampled candidates through the simulate stage's work per object task
  (its ``ObjectTrials`` scene, then ``run`` and the penetration of each settled grasp):
  trials/s/core;
- *evaluate*: the evaluate stage's whole path, inline, into a fresh folder: read the
  predictions, check every row, derive each pre-grasp (back-off, opening, clearing),
  run the trial and penetration, write the shards, merge ``outcomes.parquet``:
  evaluated grasps/s/core (the report and its plots, paid once per evaluation, are
  timed apart);
- *bare*: the very trial inputs the evaluation derived, through the same per-trial work
  without the evaluation around it. ``overhead`` = evaluate / bare - 1: what reading
  predictions and deriving pre-grasps cost on top of the physics.

Outcomes of *evaluate* and *bare* must agree grasp for grasp (the benchmark stops
otherwise). Figures are medians over repeats. Ends with one JSON line.
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_sim import Workload, build_workloads  # noqa: E402

from graspdata.config import EvaluateStageConfig, SampleStageConfig  # noqa: E402
from graspdata.evaluation import predictions as preds  # noqa: E402
from graspdata.evaluation.report import summarize  # noqa: E402
from graspdata.evaluation.run import (  # noqa: E402
    evaluate_object,
    merge_outcomes,
    plan_evaluation,
)
from graspdata.evaluation.source import open_source  # noqa: E402
from graspdata.evaluation.stage import rule_for  # noqa: E402
from graspdata.hands import get_hand  # noqa: E402
from graspdata.sim.object_trials import ObjectTrials  # noqa: E402
from graspdata.trial_params import SimParams, trial_params_payload  # noqa: E402
from graspdata.workdir import trials_dir  # noqa: E402

QUICK = {"objects": 3, "candidates": 40, "repeats": 3}
FULL = {"objects": 6, "candidates": 120, "repeats": 3}


def candidate_row(trial) -> dict:
    return {
        "pregrasp_wrist_translation": trial.wrist_pos_m,
        "pregrasp_wrist_quaternion_wxyz": trial.wrist_quat_wxyz,
        "pregrasp_joint_angles": trial.pregrasp_theta_rad,
        "target_joint_angles": trial.target_theta_rad,
        "seed": trial.seed,
    }


def run_trials(workload: Workload, rows: list[dict]) -> tuple[float, list[tuple]]:
    """The simulate stage's work on one object's ``rows``: its scene (built per object
    task, as the stage does), every trial, every penetration: (CPU seconds, outcomes)."""
    start = time.process_time()
    trials = ObjectTrials(get_hand(), workload.object_dir, SimParams())
    outcomes = []
    for row in rows:
        result = trials.run(row)
        depth = trials.penetration(result)
        outcomes.append((result.success, result.settled_theta_rad, depth))
    return time.process_time() - start, outcomes


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--objects", type=int)
    parser.add_argument("--candidates", type=int)
    parser.add_argument("--repeats", type=int)
    args = parser.parse_args()
    sizes = dict(QUICK if args.quick else FULL)
    sizes.update({k: v for k in sizes if (v := getattr(args, k)) is not None})
    hand, params = get_hand(), SimParams()
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        workdir = root / "work"
        sample_config = SampleStageConfig(candidates_per_object=sizes["candidates"])
        prepare_start = time.perf_counter()
        workloads = build_workloads(workdir, hand, sizes["objects"], sample_config)
        trials_dir(workdir).mkdir(parents=True, exist_ok=True)
        (trials_dir(workdir) / "trial_params.json").write_text(
            json.dumps(trial_params_payload(params))
        )
        by_id = {w.object_id: w for w in workloads}
        sampled = {w.object_id: [candidate_row(t) for t in w.inputs] for w in workloads}
        rows = []
        for w in workloads:
            trials = ObjectTrials(hand, w.object_dir, params)
            for row in sampled[w.object_id]:
                result = trials.run(row)
                if result.settled_wrist_pos_m is not None:
                    rows.append(
                        {
                            "object_id": w.object_id,
                            "wrist_translation": list(result.settled_wrist_pos_m),
                            "wrist_quaternion_wxyz": list(result.settled_wrist_quat_wxyz),
                            "joint_angles": list(result.settled_theta_rad),
                        }
                    )
        predictions = root / "generated.parquet"
        pq.write_table(pa.Table.from_pylist(rows), predictions)
        settings = EvaluateStageConfig(predictions=[predictions], objects=workdir)
        source = open_source(workdir)
        prepare_s = time.perf_counter() - prepare_start
        figures: dict[str, list[float]] = {"simulate": [], "evaluate": [], "bare": [], "report": []}
        n_sampled = sum(len(v) for v in sampled.values())
        for repeat in range(sizes["repeats"]):
            simulate_s = sum(run_trials(by_id[o], r)[0] for o, r in sampled.items())
            out = root / f"eval-{repeat}"
            start = time.process_time()
            table = preds.read_predictions(predictions)
            plan = plan_evaluation(
                [(table, "generated")], source, out, rule_for(settings, params), True
            )
            for job in plan.jobs:
                evaluate_object(job)
            outcomes = merge_outcomes(plan, out)
            evaluate_s = time.process_time() - start
            start = time.process_time()
            summarize(outcomes, source.object_sets, hand.finger_names, hand.joint_limits_rad, {})
            report_s = time.process_time() - start
            bare_s, bare = 0.0, []
            for job in plan.jobs:
                shard = pq.read_table(job.shard).to_pylist()
                seconds, outcome = run_trials(by_id[job.object_id], shard)
                bare_s += seconds
                bare += [(o[0], o[1]) for o in outcome]
            evaluated = [
                (r["success"], tuple(r["settled_joint_angles"] or ()))
                for job in plan.jobs
                for r in pq.read_table(job.shard).to_pylist()
            ]
            replayed = [
                (s, tuple(np.asarray(t, np.float32).tolist()) if t else ()) for s, t in bare
            ]
            if evaluated != replayed:
                raise SystemExit("evaluate and bare trials disagree: not the same physics")
            shutil.rmtree(out)
            for name, value in (
                ("simulate", simulate_s),
                ("evaluate", evaluate_s),
                ("bare", bare_s),
                ("report", report_s),
            ):
                figures[name].append(value)
        median = {k: statistics.median(v) for k, v in figures.items()}
        n_evaluated = len(rows)
        result = {
            "objects": len(workloads),
            "sampled_trials": n_sampled,
            "evaluated_grasps": n_evaluated,
            "repeats": sizes["repeats"],
            "simulate_trials_per_s_per_core": n_sampled / median["simulate"],
            "evaluated_grasps_per_s_per_core": n_evaluated / median["evaluate"],
            "bare_trials_per_s_per_core": n_evaluated / median["bare"],
            "overhead": median["evaluate"] / median["bare"] - 1.0,
            "summary_s": median["report"],
            "prepare_s": prepare_s,
        }
        print(
            f"{'simulate stage trials/s/core':36} {result['simulate_trials_per_s_per_core']:8.1f}"
        )
        print(f"{'evaluated grasps/s/core':36} {result['evaluated_grasps_per_s_per_core']:8.1f}")
        print(f"{'same trials bare/s/core':36} {result['bare_trials_per_s_per_core']:8.1f}")
        print(f"{'overhead (evaluate / bare - 1)':36} {result['overhead']:8.3f}")
        print(json.dumps(result))


if __name__ == "__main__":
    main()
