"""The data cards' plots: what a figure shows when a release has nothing of one kind."""

from __future__ import annotations

import warnings

from matplotlib.figure import Figure

from graspdata.release.datacard import legend_if_labelled


def test_no_legend_and_no_warning_when_nothing_was_labelled():
    axes = Figure().subplots()
    axes.hist([], bins=3)  # a release without failures: nothing drawn under "failed"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        legend_if_labelled(axes, fontsize=8)
    assert axes.get_legend() is None


def test_legend_names_what_was_plotted():
    axes = Figure().subplots()
    axes.hist([0.1, 0.2], bins=3, label="successful")
    legend_if_labelled(axes, fontsize=8)
    assert [t.get_text() for t in axes.get_legend().get_texts()] == ["successful"]
