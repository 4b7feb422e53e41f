"""Fixtures several test files share (helpers they import by name: ``cli_fixtures``,
``analysis_fixtures``, ``bus_fixtures``)."""

import os

import pytest

from proxexp import parallel
from proxexp.config import HandConfig
from proxexp.hand import HandDescription

# pytest-xdist's workers (-n) share the machine's cores, as a sweep's jobs do.
if "PYTEST_XDIST_WORKER_COUNT" in os.environ:
    parallel.share_cores(int(os.environ["PYTEST_XDIST_WORKER_COUNT"]))


@pytest.fixture(scope="session")
def hand() -> HandDescription:
    """hand=pinning, as every stage builds it from the default ``HandConfig``."""
    return HandDescription.from_config(HandConfig())
