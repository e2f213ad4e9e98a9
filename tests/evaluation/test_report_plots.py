"""The evaluation's plots, from outcomes made up here (no trial runs)."""

from __future__ import annotations

import pyarrow as pa

from graspdata.evaluation.report import PLOTS, depth_figure, write_plots


def _outcomes() -> pa.Table:
    return pa.table(
        {
            "method": ["a", "a", "a", "b", "b"],
            "penetration_depth_m": [0.001, 0.002, None, 0.0005, None],  # None: not settled
            "generated_penetration_depth_m": [0.01, 0.02, 0.015, 0.0, None],  # None: invalid
        }
    )


def _summary() -> dict:
    method = {"by_object": {"o": {"success_rate": 0.5}}}
    return {"methods": {"a": method, "b": method}}


def test_the_depth_plot_shows_settled_and_generated_depth_per_method():
    """It showed the settled depth only; a generator's hands inside the object hid there."""
    figure = depth_figure(["a", "b"], _outcomes())
    axes = figure.axes[0]
    labels = axes.get_legend_handles_labels()[1]
    assert labels == [
        "a: settled",
        "a: generated, as given",
        "b: settled",
        "b: generated, as given",
    ]
    assert [t.get_text() for t in axes.get_legend().get_texts()] == labels
    pairs = [axes.patches[i : i + 2] for i in (0, 2)]
    for settled, generated in pairs:  # one colour per method, filled vs outlined
        assert settled.get_facecolor()[:3] == generated.get_edgecolor()[:3]
        assert settled.get_fill() and not generated.get_fill()


def test_the_plots_are_the_same_bytes_every_time(tmp_path):
    for out in (tmp_path / "one", tmp_path / "two"):
        write_plots(out, _summary(), _outcomes())
    for plot in PLOTS.values():
        assert (tmp_path / "one" / plot).read_bytes() == (tmp_path / "two" / plot).read_bytes()


def test_without_penetration_the_depth_plot_has_no_legend():
    table = _outcomes()
    nulls = pa.nulls(table.num_rows, pa.float64())
    table = table.set_column(1, "penetration_depth_m", nulls)
    table = table.set_column(2, "generated_penetration_depth_m", nulls)
    assert depth_figure(["a", "b"], table).axes[0].get_legend() is None
