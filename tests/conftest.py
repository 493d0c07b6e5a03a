import os

import pytest


@pytest.fixture(scope="session", autouse=True)
def _session_cache(tmp_path_factory):
    """Each test session gets its own on-disk cache, so tests never read a stale entry."""
    if "FLUTTER_ENV_TEST_CACHE" in os.environ:
        os.environ["FLUTTER_ENV_CACHE"] = os.environ["FLUTTER_ENV_TEST_CACHE"]
    else:
        os.environ["FLUTTER_ENV_CACHE"] = str(tmp_path_factory.mktemp("flutter_env_cache"))
    yield


@pytest.fixture(scope="session")
def newsom_models():
    from flutter_env.wings import NEWSOM

    return {m: NEWSOM.model(m) for m in NEWSOM.machs}
