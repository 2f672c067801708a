"""Suite-wide rules: reproducible property tests, and no error that hides behind a retry.

Hypothesis profiles (``HYPOTHESIS_PROFILE``):
  ci    the default (``make test``, CI): derandomized, so every run draws the same examples
        and a failure reproduces with the same command; no example database, no deadline
        (a loaded 2-core machine must not turn a slow example into a failure).
  long  ``make test-long``: random draws, 10x each test's example count, with the database
        so a failure found once is replayed first next time.
Fuzz tests read their count from ``FUZZ_EXAMPLES`` (``make test-long`` raises it as well).

Swallowed errors: the mock's message handler, its fleet tick and the link transports log an
exception and go on (a bad datagram must not kill a vehicle). Each one is also counted on its
object (``handler_errors``, ``tick_errors``, ``rx_errors``). Here every ERROR record from
``companion``/``sitl_mock`` fails the test that was running, and so does a non-zero counter
on any fleet or transport the test made, so a handler bug fails a test instead of showing up
as a timeout. A test that provokes such an error on purpose says so with
``@pytest.mark.logged_errors``.
"""

from __future__ import annotations

import logging
import os
import weakref

import pytest
from hypothesis import HealthCheck, settings

LONG_FACTOR = 10

settings.register_profile(
    "ci",
    derandomize=True,
    database=None,
    deadline=None,
    print_blob=True,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.register_profile(
    "long",
    derandomize=False,
    deadline=None,
    print_blob=True,
    max_examples=100 * LONG_FACTOR,
    suppress_health_check=[HealthCheck.too_slow],
)
PROFILE = os.environ.get("HYPOTHESIS_PROFILE", "ci")
settings.load_profile(PROFILE)

WATCHED = ("companion", "sitl_mock")


def pytest_report_header(config: pytest.Config) -> str:
    s = settings.default
    how = "derandomized (fixed draws)" if s.derandomize else "random draws"
    fuzz = os.environ.get("FUZZ_EXAMPLES", "default")
    return f"hypothesis profile: {PROFILE}, {how}; FUZZ_EXAMPLES={fuzz}"


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line(
        "markers", "logged_errors: this test provokes an ERROR log from companion/sitl_mock"
    )


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Under the long profile, a test's own ``max_examples`` grows by LONG_FACTOR too.

    ``@settings(max_examples=...)`` on a test wins over any profile, so without this the long
    run would only change the draws. Hypothesis keeps a test's settings on the attribute below
    (its own ``@seed`` decorator rewrites it the same way).
    """
    if PROFILE != "long":
        return
    for item in items:
        fn = getattr(item, "obj", None)
        if not getattr(fn, "is_hypothesis_test", False):
            continue
        own = fn._hypothesis_internal_use_settings
        fn._hypothesis_internal_use_settings = settings(
            own, max_examples=own.max_examples * LONG_FACTOR, derandomize=False
        )


class _ErrorRecords(logging.Handler):
    """Keeps ERROR and worse records from the product's and the mock's loggers."""

    def __init__(self) -> None:
        super().__init__(logging.ERROR)
        self.records: list[logging.LogRecord] = []

    def emit(self, record: logging.LogRecord) -> None:
        if record.name.split(".")[0] in WATCHED:
            self.records.append(record)


_HANDLER = _ErrorRecords()
logging.getLogger().addHandler(_HANDLER)

# every fleet and transport made during a test, to read their error counters afterwards
_MADE: list[weakref.ref] = []


def _track(cls: type) -> None:
    init = cls.__init__

    def __init__(self, *args, **kwargs):  # noqa: N807
        init(self, *args, **kwargs)
        _MADE.append(weakref.ref(self))

    cls.__init__ = __init__  # type: ignore[method-assign]


def _install_trackers() -> None:
    from companion.link.transports import Transport
    from sitl_mock.fleet import MockFleet
    from sitl_mock.vehicle import MockVehicle

    _track(MockFleet)
    _track(MockVehicle)
    _track(Transport)  # subclasses call Transport.__init__


_install_trackers()


def error_counts() -> list[str]:
    """The non-zero swallowed-error counters of the fleets/transports made since the last test."""
    out = []
    for ref in _MADE:
        obj = ref()
        for name in ("rx_errors", "tick_errors", "handler_errors"):
            if getattr(obj, name, 0):
                out.append(f"{type(obj).__name__} {id(obj):#x}: {name} = {getattr(obj, name)}")
    return out


@pytest.fixture(autouse=True)
def no_logged_errors(request: pytest.FixtureRequest):
    """Fails the test when companion/sitl_mock logged an error or counted a swallowed one."""
    _HANDLER.records.clear()
    _MADE.clear()
    yield _HANDLER.records
    got, _HANDLER.records[:] = list(_HANDLER.records), []
    counts = error_counts()
    _MADE.clear()
    if (got or counts) and request.node.get_closest_marker("logged_errors") is None:
        lines = list(counts)
        for r in got[:5]:
            lines.append(f"{r.name}: {r.getMessage()}")
            if r.exc_info and r.exc_info[1] is not None:
                lines.append(f"    {type(r.exc_info[1]).__name__}: {r.exc_info[1]}")
        pytest.fail(f"{len(got)} error(s) logged during the test:\n" + "\n".join(lines))
