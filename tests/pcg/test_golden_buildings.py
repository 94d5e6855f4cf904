"""Behaviour unchanged: the same prompt and seed give byte-identical building folders to the
ones recorded in tests/data/golden_buildings.json (tests/golden.py says how they were made)."""

import json

import pytest

from golden import GOLDEN, PROMPTS, building_hashes, generate_building

pytestmark = pytest.mark.slow  # out of `make test-fast`: see the README


@pytest.mark.parametrize("name", sorted(PROMPTS))
def test_the_building_is_byte_identical_to_its_record(name, tmp_path):
    expected = json.loads(GOLDEN.read_text(encoding="utf-8"))[name]
    got = building_hashes(generate_building(name, tmp_path))
    assert sorted(got) == sorted(expected), "the file set changed"
    changed = [path for path in expected if got[path] != expected[path]]
    assert not changed, f"{len(changed)} of {len(expected)} files changed, e.g. {changed[:5]}"
