# pytest suite of the Python module bumpless (issue 13). ctest runs it (tests/python/CMakeLists.txt)
# with PYTHONPATH at <build>/python, BUMPLESS_CLI the `bumpless` program of the same build and
# BUMPLESS_DATA_DIR the repository's data/. By hand, from the checkout:
#   PYTHONPATH=build/release/python BUMPLESS_CLI=build/release/apps/bumpless \
#     BUMPLESS_DATA_DIR=data /usr/bin/python3 -m pytest -p no:cacheprovider tests/python
import os
import pathlib

import pytest


@pytest.fixture
def cli():
    path = os.environ.get("BUMPLESS_CLI")
    if not path:
        pytest.skip("BUMPLESS_CLI (the bumpless program) not given")
    return pathlib.Path(path)


@pytest.fixture
def data_dir():
    here = pathlib.Path(__file__).resolve().parents[2] / "data"
    return pathlib.Path(os.environ.get("BUMPLESS_DATA_DIR", here))
