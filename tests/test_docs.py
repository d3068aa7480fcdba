"""The API reference builds from the docstrings (docs/api.md): pdoc renders the public API
of ``morseplan`` (the names of ``morseplan.__all__`` and its documented submodules) without
a warning, so a docstring or annotation that breaks the reference fails the tests. Skipped,
saying why, when pdoc is not installed (it is in the ``test`` extra)."""

from __future__ import annotations

import warnings

import pytest


def test_the_api_reference_builds_without_warnings(tmp_path):
    pytest.importorskip("pdoc", reason="pdoc is not installed (pip install pdoc, or the test extra): the API reference is not built")
    from pdoc import pdoc, render

    render.configure(docformat="restructuredtext")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # pdoc reports what it cannot render as warnings
            pdoc("morseplan", output_directory=tmp_path)
    finally:
        render.configure()
    page = (tmp_path / "morseplan.html").read_text(encoding="utf-8")
    for anchor in ("Roadmap.build", "Roadmap.load", "RecoveryPlanner", "Execution", "MovingObstacles.random", "Robot.from_urdf", "ConfigError"):
        assert f'id="{anchor}"' in page, anchor
    assert (tmp_path / "morseplan" / "robots.html").exists() and (tmp_path / "index.html").exists()
