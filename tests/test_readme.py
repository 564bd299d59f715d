"""The README's examples cannot go stale: every ``$`` block is run (the ones that take minutes
by ``make readme`` only; here their commands must still parse) and must print what the README
shows, timings aside."""

from __future__ import annotations

import pytest

from tests.readme_check import README, RECIPES, SHARED, blocks, check_parses, normalise, run_block

BLOCKS = blocks(README.read_text())


def test_every_example_block_has_a_recipe():
    assert len(BLOCKS) >= 10
    assert [b.key for b in BLOCKS if b.key not in RECIPES] == []
    assert set(RECIPES) == {b.key for b in BLOCKS}  # and no recipe outlives its block


@pytest.mark.parametrize("block", [b for b in BLOCKS if not RECIPES[b.key].slow], ids=str)
def test_an_example_prints_what_the_readme_shows(block, tmp_path):
    if RECIPES[block.key].shared and not SHARED.exists():
        pytest.skip("needs ../shared/data (real data, not in this checkout)")
    got = run_block(block, tmp_path)
    assert normalise(got) == normalise(block.lines)


@pytest.mark.parametrize("block", [b for b in BLOCKS if RECIPES[b.key].slow], ids=str)
def test_a_slow_example_still_parses(block):
    assert check_parses(block) == []
