"""Fixtures shared by the Python tests: the built-in robots (immutable, so one per session)."""

from __future__ import annotations

import cablerobot
import pytest


@pytest.fixture(scope="session")
def dual():
    return cablerobot.load_robot("dual_stage")


@pytest.fixture(scope="session")
def single():
    return cablerobot.load_robot("single_stage")
