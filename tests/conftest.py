"""Every test runs from a working folder outside the repository.

``python -m qcusd`` (as the subprocess tests run it) puts the working folder first on
``sys.path``; from the repository root that would import the source tree's ``qcusd`` instead of
the installed package, whose ``qcusd.renderer`` and ``qcusd.schemas`` only the install maps in.
Tests run against the installed package, as a user's commands do."""

import os

import pytest


@pytest.fixture(autouse=True, scope="session")
def _outside_the_source_tree(tmp_path_factory):
    before = os.getcwd()
    os.chdir(tmp_path_factory.mktemp("cwd"))
    yield
    os.chdir(before)
