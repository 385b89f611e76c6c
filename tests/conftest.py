"""Shared fixtures: the shipped configuration, and the commands a test runs as separate processes (fixtures rather
than imports, so a test that starts a process names it in its signature). Under CI hypothesis draws the same
examples every run (derandomize), so a CI result is reproducible with CI=true; elsewhere it explores afresh each
run."""

import os
from collections.abc import Callable

import pytest
from hypothesis import settings

from tests.support import processes
from uvsitl.config import Config, load_config

settings.register_profile("ci", derandomize=True)
if os.environ.get("CI"):
    settings.load_profile("ci")


@pytest.fixture(scope="session")
def config() -> Config:
    return load_config()


@pytest.fixture(scope="session")
def python() -> Callable:
    """processes.python: `python ARGS` in a fresh interpreter."""
    return processes.python


@pytest.fixture(scope="session")
def uvsitl() -> Callable:
    """processes.uvsitl: the `uvsitl` command as a user runs it."""
    return processes.uvsitl


@pytest.fixture(scope="session")
def uvgcs() -> Callable:
    """processes.uvgcs: the `uvgcs` command as a user runs it."""
    return processes.uvgcs
