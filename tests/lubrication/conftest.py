import pytest


@pytest.fixture(scope="session")
def lub_db(tmp_path_factory):
    """Default thesis table, built once into a temporary cache dir."""
    import os
    from trubal.lubrication import database
    old = os.environ.get("TRUBAL_CACHE_DIR")
    os.environ["TRUBAL_CACHE_DIR"] = str(tmp_path_factory.mktemp("lubcache"))
    try:
        database._MEMO.clear()
        db = database.get_database()
        yield db
    finally:
        if old is None:
            os.environ.pop("TRUBAL_CACHE_DIR", None)
        else:
            os.environ["TRUBAL_CACHE_DIR"] = old
