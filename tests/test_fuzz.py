"""Hypothesis-driven mutation of valid loader inputs (tests/fuzz_targets.py): a typed morseplan
error or a valid object, never another exception, a hang or a crash. Bounded: 40 examples per
loader (a few seconds); benches/fuzz_loaders.py runs the same targets for longer."""

from __future__ import annotations

import signal

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fuzz_targets import TARGETS, run_one, seeds_load


class Hang(Exception):
    pass


def _alarm(signum, frame):
    raise Hang("a loader ran for more than 10 s")


def test_seed_files_load(tmp_path):
    seeds_load(str(tmp_path))


@pytest.mark.parametrize("target", list(TARGETS))
def test_mutated_files_load_or_fail_typed(target, tmp_path_factory):
    folder = str(tmp_path_factory.mktemp(target))

    @settings(max_examples=40, deadline=None, database=None, suppress_health_check=list(HealthCheck))
    @given(rng=st.randoms(use_true_random=False), ops=st.integers(1, 4))
    def check(rng, ops):
        old = signal.signal(signal.SIGALRM, _alarm)
        signal.alarm(10)
        try:
            assert run_one(target, folder, rng, ops) in ("ok", "typed")
        finally:
            signal.alarm(0)
            signal.signal(signal.SIGALRM, old)

    check()
