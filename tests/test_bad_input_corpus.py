"""A seeded corpus of malformed scenarios, mutated from the shipped ones (tests/corpus_lib.py):
every case is rejected by the validation `cosim run` starts with, naming the file and the key
path (or the line), or is valid; none escapes as a traceback, hangs, or quotes a file it read.

The default here is small (validation only, in-process); bench/bench_bad_input_corpus.py runs
the large corpus and prints the outcome table.
"""

from __future__ import annotations

import collections

import corpus_lib
import pytest

SEED, CASES = 20261215, 200
GUARD_S = 120  # a case still validating after this long is a hang (it fails the test)


@pytest.fixture(scope="module")
def outcomes(tmp_path_factory):
    return corpus_lib.run(SEED, CASES, tmp_path_factory.mktemp("corpus"), GUARD_S)


def test_corpus_covers_every_kind_of_bad_input(outcomes):
    categories = collections.Counter(o.case.category for o in outcomes)
    needed = ["duration", "parameter", "name", "unit_name", "duplicate_key", "encoding", "alias"]
    needed += ["nesting", "size", "file_extends", "file_table", "file_fmu"]
    assert [c for c in needed if categories[c] == 0] == []
    assert sum(o.case.expect == "invalid" for o in outcomes) > 0.6 * CASES


@pytest.mark.parametrize("row", ["traceback", "hang", "unlocated", "leaked", "accepted"])
def test_no_case_ends_in(outcomes, row):
    bad = [f"{o.case.category} ({o.case.notes}): {o.detail}" for o in outcomes if o.row == row]
    assert bad == []


def test_every_rejection_names_its_file_and_where(outcomes):
    rejected = [o for o in outcomes if o.row == "rejected"]
    assert len(rejected) > 0.7 * CASES


def test_the_generator_is_deterministic():
    a = [(c.category, c.text) for c in corpus_lib.generate(SEED, 40)]
    b = [(c.category, c.text) for c in corpus_lib.generate(SEED, 40)]
    assert a == b
