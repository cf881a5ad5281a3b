"""Distributed's ``sync`` race on Ctrl-C (a CI run's `--dask-local` interrupt test printed its traceback):
the interrupt schedules ``cancel`` on the loop thread, which raises NameError there when the call had not
started. Reproduced here deterministically with distributed's own ``sync``; the filter drops that record only."""

import logging
import threading

import pytest

from pathfollow.experiments.executor_dask import SyncCancelRace

distributed = pytest.importorskip("distributed")


class _InterruptedEvent(threading.Event):
    """An Event whose first wait is a Ctrl-C, as the main thread sees it inside ``sync``."""

    first = True

    def wait(self, timeout=None):
        if _InterruptedEvent.first:
            _InterruptedEvent.first = False
            raise KeyboardInterrupt
        return super().wait(timeout)


def _race_records(monkeypatch, with_filter: bool) -> list[logging.LogRecord]:
    from distributed import utils
    from distributed.utils import LoopRunner

    records: list[logging.LogRecord] = []

    class _Keep(logging.Handler):
        def emit(self, record):
            records.append(record)

    logger = logging.getLogger("tornado.application")
    handler, race = _Keep(level=logging.ERROR), SyncCancelRace()
    logger.addHandler(handler)
    if with_filter:
        logger.addFilter(race)
    runner = LoopRunner(asynchronous=False)
    runner.start()
    try:
        blocked, release = threading.Event(), threading.Event()

        def block():  # the loop thread is busy: sync's call cannot start before the interrupt
            blocked.set()
            release.wait(5)

        runner.loop.add_callback(block)
        blocked.wait(5)

        async def nothing():
            return None

        monkeypatch.setattr(utils.threading, "Event", _InterruptedEvent)
        _InterruptedEvent.first = True
        with pytest.raises(KeyboardInterrupt):
            utils.sync(runner.loop, nothing)
        monkeypatch.undo()
        release.set()
        done = threading.Event()
        runner.loop.add_callback(done.set)  # after the cancel callback: the loop has run it
        assert done.wait(5)
    finally:
        runner.stop()
        logger.removeHandler(handler)
        logger.removeFilter(race)
    return records


def test_the_race_is_real_and_its_record_alone_is_dropped(monkeypatch):
    unfiltered = _race_records(monkeypatch, with_filter=False)
    if not unfiltered:
        pytest.skip("this distributed's sync no longer fails its cancel (the filter is moot)")
    assert any(isinstance(r.exc_info[1], NameError) and "sync.<locals>.cancel" in r.getMessage() for r in unfiltered)
    assert _race_records(monkeypatch, with_filter=True) == []
    other = logging.LogRecord("tornado.application", logging.ERROR, __file__, 1, "Exception in callback %r", ("x",), None)
    try:
        raise NameError("another name")
    except NameError as exc:
        other.exc_info = (NameError, exc, exc.__traceback__)
    assert SyncCancelRace().filter(other), "a NameError from elsewhere must still be logged"
