"""The man pages document every option the tools accept (and nothing they do not)."""
import os
import re
import subprocess

import pytest

from conftest import BATCH

HERE = os.path.dirname(os.path.abspath(__file__))
TUI = os.environ.get("IMUCAL_TUI", os.path.join(HERE, "..", "..", "build", "tools", "imucal-tui", "imucal-tui"))


def help_options(exe):
    text = subprocess.run([exe, "--help"], capture_output=True, text=True).stdout
    return set(re.findall(r"(--[a-z][a-z0-9-]*)", text.split("Examples:")[0]))


def man_options(page):
    roff = open(os.path.join(HERE, "..", "..", "docs", "man", page)).read().replace("\\-", "-")
    return set(re.findall(r"(--[a-z][a-z0-9-]*)", roff))


@pytest.mark.parametrize("exe,page", [(BATCH, "imucal-batch.1"), (TUI, "imucal-tui.1")])
def test_man_page_lists_every_option(exe, page):
    opts, man = help_options(exe), man_options(page)
    assert len(opts) > 10
    assert opts - man == set(), f"{page} lacks {sorted(opts - man)}"
    assert man - opts == set(), f"{page} documents options the tool does not have: {sorted(man - opts)}"
