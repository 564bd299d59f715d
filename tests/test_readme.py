"""The README's and the docs' examples cannot go stale: every ``$`` block is run (the ones that
take minutes by ``make readme`` only; here their commands must still parse) and must print what
the document shows, timings aside; and docs/commands.md is what the parsers say."""

from __future__ import annotations

import pytest

from tests.readme_check import (
    COMMANDS_MD,
    DOCUMENTS,
    RECIPES,
    SHARED,
    check_parses,
    command_reference,
    every_block,
    normalise,
    run_block,
)

BLOCKS = every_block()


def test_every_example_block_has_a_recipe():
    assert len(BLOCKS) >= 10 and len(DOCUMENTS) >= 8
    keys = [b.key for b in BLOCKS]
    assert [k for k in keys if k not in RECIPES] == []
    assert len(set(keys)) == len(keys)  # a recipe is one block's
    assert set(RECIPES) == set(keys)  # and no recipe outlives its block


def test_the_readme_stays_a_page():
    lines = DOCUMENTS[0].read_text().splitlines()
    assert len(lines) <= 200
    assert "make demo" in lines[lines.index("## Start") + 3]


def test_the_command_reference_is_what_the_parsers_say():
    assert COMMANDS_MD.read_text() == command_reference(), "run make readme"


def _id(block) -> str:
    return f"{block.document.name}: {block}"


@pytest.mark.parametrize("block", [b for b in BLOCKS if not RECIPES[b.key].slow], ids=_id)
def test_an_example_prints_what_the_document_shows(block, tmp_path):
    if RECIPES[block.key].shared and not SHARED.exists():
        pytest.skip("needs ../shared/data (real data, not in this checkout)")
    got = run_block(block, tmp_path)
    assert normalise(got) == normalise(block.lines)


@pytest.mark.parametrize("block", [b for b in BLOCKS if RECIPES[b.key].slow], ids=_id)
def test_a_slow_example_still_parses(block):
    assert check_parses(block) == []
