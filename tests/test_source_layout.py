"""The core's files show what they hold (issue #23): a `mod.rs` holds the module's docs and its
re-exports (at most 150 lines), and a core file of more than 600 lines before its tests says at
its top why it is one file ("on purpose"); the README's layout table names the files of the
modules split by role. Skipped when the Rust sources are not beside the package (an installed
wheel)."""

from __future__ import annotations

import os
import re

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CORE = os.path.join(ROOT, "rust", "morseplan-core", "src")
MOD_RS_LINES = 150
FILE_LINES = 600


def _core_files():
    if not os.path.isdir(CORE):
        pytest.skip(f"the core's sources are not at {CORE}")
    for folder, _, names in os.walk(CORE):
        for name in names:
            if name.endswith(".rs"):
                yield os.path.join(folder, name)


def _lines_before_tests(text: str) -> int:
    head = text.split("#[cfg(test)]", 1)[0]
    return head.count("\n")


def test_mod_rs_files_hold_docs_and_re_exports_only():
    long = {os.path.relpath(p, CORE): n for p in _core_files() if os.path.basename(p) == "mod.rs" for n in [_lines_before_tests(open(p, encoding="utf-8").read())] if n > MOD_RS_LINES}
    assert not long, f"mod.rs files over {MOD_RS_LINES} lines: {long}"


def test_long_core_files_say_why_they_are_one_file():
    unexplained = {}
    for p in _core_files():
        text = open(p, encoding="utf-8").read()
        n = _lines_before_tests(text)
        header = "\n".join(re.findall(r"^//!.*$", text.split("\nuse ", 1)[0], flags=re.M))
        if n > FILE_LINES and "on purpose" not in header:
            unexplained[os.path.relpath(p, CORE)] = n
    assert not unexplained, f"core files over {FILE_LINES} lines without a reason at their top: {unexplained}"


def test_the_readme_layout_names_the_split_files():
    readme = open(os.path.join(ROOT, "README.md"), encoding="utf-8").read()
    for name in ("overlay.rs", "search.rs", "executor.rs", "online.rs", "cover.rs", "self_clearance.rs"):
        assert f"`{name}`" in readme, name
