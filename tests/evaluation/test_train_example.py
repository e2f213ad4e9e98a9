"""The example trainer closes the loop: its CVAEs' sampled grasps go through ``evaluate``."""

from __future__ import annotations


def _example():
    from tests.stream.test_train_example import _example as load

    return load()


def test_evaluate_prints_seed_000s_tables_for_seen_and_unseen(release, tmp_path, capsys):
    results = _example().main(
        [str(release), "--experiences", "2", "--steps", "3", "--evaluate", "2",
         "--evaluate-out", str(tmp_path / "eval")]
    )  # fmt: skip
    printed = capsys.readouterr().out
    assert "Table IV (seen objects, 2 grasps each)" in printed
    assert "Table V (unseen objects, 2 grasps each)" in printed
    assert "| finetune |" in printed and "| er |" in printed
    for result in results:
        assert 0.0 <= result["success_rate_seen"] <= 1.0
    outcomes = tmp_path / "eval" / "seen" / "outcomes.parquet"
    assert outcomes.is_file()
