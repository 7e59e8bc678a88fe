"""Fixtures: a ground station, the fake vehicle and `flightstack sitl` processes, each stopped after its test."""

from __future__ import annotations

import os
import sys

import pytest

sys.path.insert(0, os.path.dirname(__file__))  # the helpers beside this file (tests are not a package)
from mavlink_harness import FakeVehicle, Gcs, SitlProcess  # noqa: E402


@pytest.fixture
def gcs():
    g = Gcs()
    yield g
    g.close()


@pytest.fixture
def make_fake_vehicle(gcs, tmp_path):
    """A fake vehicle talking to `gcs`, with extra Sitl options; stopped after the test."""
    started: list[FakeVehicle] = []

    def make(**kw) -> FakeVehicle:
        v = FakeVehicle([gcs.url], log_dir=str(tmp_path), **kw)
        started.append(v)
        gcs.wait_vehicle(timeout=10)
        return v

    yield make
    for v in started:
        v.stop()


@pytest.fixture
def fake_vehicle(make_fake_vehicle):
    return make_fake_vehicle()


@pytest.fixture
def sitl(tmp_path):
    """Start `flightstack sitl` with the given arguments; every process started is stopped."""
    started: list[SitlProcess] = []

    def start(*args: str) -> SitlProcess:
        p = SitlProcess(*args, log_dir=tmp_path)
        started.append(p)
        return p

    yield start
    for p in started:
        p.close()
