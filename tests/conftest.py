"""Fixtures several test files share (helpers they import by name: ``cli_fixtures``,
``analysis_fixtures``, ``bus_fixtures``)."""

import pytest

from proxexp.config import HandConfig
from proxexp.hand import HandDescription


@pytest.fixture(scope="session")
def hand() -> HandDescription:
    """hand=pinning, as every stage builds it from the default ``HandConfig``."""
    return HandDescription.from_config(HandConfig())
