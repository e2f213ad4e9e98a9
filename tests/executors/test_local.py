"""Executors: every item gets exactly one result; a failing or crashing task fails alone."""

from __future__ import annotations

import os

import pytest

from graspdata.executors import InlineExecutor, LocalProcessExecutor, make_executor


def square_or_fail(value: int) -> int:
    if value == 3:
        raise ValueError("three is not allowed")
    return value * value


def crash_on_five(value: int) -> int:
    if value == 5:
        os._exit(17)  # a native crash: the worker process dies
    return value


@pytest.mark.parametrize("executor", [InlineExecutor(), LocalProcessExecutor(2)])
def test_results_cover_every_item_and_errors_are_data(executor):
    with executor:
        results = sorted(
            executor.map_unordered(square_or_fail, list(range(6))), key=lambda r: r.index
        )
    assert [r.index for r in results] == list(range(6))
    assert [r.value for r in results if r.ok] == [0, 1, 4, 16, 25]
    (failed,) = [r for r in results if not r.ok]
    assert failed.index == 3
    assert failed.error == "ValueError: three is not allowed"


def test_a_dying_worker_fails_only_its_task():
    with LocalProcessExecutor(2) as executor:
        results = {r.index: r for r in executor.map_unordered(crash_on_five, list(range(8)))}
    assert sorted(results) == list(range(8))
    assert not results[5].ok and "worker process died" in results[5].error
    assert all(results[i].ok and results[i].value == i for i in range(8) if i != 5)


def test_make_executor_picks_inline_for_one_worker():
    assert isinstance(make_executor("local", 1), InlineExecutor)
    assert make_executor("local", 2).workers == 2
    with pytest.raises(ValueError, match="unknown executor"):
        make_executor("cluster")


class _PoolBrokenAtSubmit:
    """A pool whose third submit finds it broken (a worker died unobserved); later pools work."""

    pools_made = 0

    def __init__(self) -> None:
        type(self).pools_made += 1
        self.broken_on = 3 if type(self).pools_made == 1 else None
        self.submitted = 0

    def submit(self, fn, item):
        from concurrent.futures import Future
        from concurrent.futures.process import BrokenProcessPool

        self.submitted += 1
        if self.submitted == self.broken_on:
            raise BrokenProcessPool("a child process terminated abruptly")
        future: Future = Future()
        future.set_result(fn(item))
        return future

    def shutdown(self, wait: bool = True, cancel_futures: bool = False) -> None:
        pass


def test_a_pool_found_broken_at_submit_loses_no_task(monkeypatch):
    executor = LocalProcessExecutor(2)
    monkeypatch.setattr(_PoolBrokenAtSubmit, "pools_made", 0)

    def get_pool():
        if executor._pool is None:
            executor._pool = _PoolBrokenAtSubmit()
        return executor._pool

    monkeypatch.setattr(executor, "_get_pool", get_pool)
    results = {r.index: r for r in executor.map_unordered(abs, list(range(-4, 4)))}
    assert sorted(results) == list(range(8))
    assert all(r.ok and r.value == abs(i - 4) for i, r in results.items())
    assert _PoolBrokenAtSubmit.pools_made >= 2


def test_a_failure_keeps_every_line_of_its_message():
    """MuJoCo's XML errors name the file and element after their first line."""
    from graspdata.executors import describe_exception

    error = ValueError("XML parse error 6:\nError=XML_ERROR_MISMATCHED_ELEMENT\n  Line=3 hand.xml")
    assert describe_exception(error) == (
        "ValueError: XML parse error 6: Error=XML_ERROR_MISMATCHED_ELEMENT Line=3 hand.xml"
    )
    assert describe_exception(KeyError()) == "KeyError"
    assert describe_exception(KeyError("no grasp 'x'")) == "KeyError: no grasp 'x'"  # no repr
    long = describe_exception(RuntimeError("x" * 2000))
    assert len(long) == len("RuntimeError: ") + 500 and long.endswith("…")
