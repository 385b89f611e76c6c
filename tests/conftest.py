"""Shared fixtures: the shipped configuration."""

import pytest

from uvsitl.config import Config, load_config


@pytest.fixture(scope="session")
def config() -> Config:
    return load_config()
