"""The break-check tool tells a caught break from a missed one and from one that could not run,
and ``docs/break_checks.md`` is its own output for the breaks it lists."""

from __future__ import annotations

import importlib
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def tool():
    sys.path.insert(0, str(REPO / "tests"))
    try:
        yield importlib.import_module("break_checks")
    finally:
        sys.path.remove(str(REPO / "tests"))


MODULE = "SCALE = 2\n\n\ndef double(x):\n    return SCALE * x\n"
TESTS = """import pytest

import mod


def test_double():
    assert mod.double(3) == 6


@pytest.mark.parametrize("x", [1, 2])
def test_double_each(x):
    assert mod.double(x) == 2 * x


def test_raises_on_text():
    with pytest.raises(TypeError):
        mod.double("a") + 1


def test_unrelated():
    assert True
"""


def test_a_break_counts_as_caught_only_when_its_test_fails_on_an_assertion(tool, tmp_path):
    (tmp_path / "mod.py").write_text(MODULE)
    (tmp_path / "test_mod.py").write_text(TESTS)
    breaks = [
        ("wrong value", "mod.py", "SCALE = 2", "SCALE = 3", "test_mod.py::test_double"),
        (
            "a parametrised test",
            "mod.py",
            "SCALE = 2",
            "SCALE = 3",
            "test_mod.py::test_double_each",
        ),
        ("by -k", "mod.py", "SCALE = 2", "SCALE = 3", "test_mod.py -k double_each"),
        ("the file", "mod.py", "SCALE = 2", "SCALE = 3", "test_mod.py"),
        ("did not raise", "mod.py", "return SCALE * x", "return 0", "test_mod.py -k raises"),
        ("no effect", "mod.py", "SCALE = 2", "SCALE = 2 + 0", "test_mod.py::test_double"),
        ("another test", "mod.py", "SCALE = 2", "SCALE = 3", "test_mod.py::test_unrelated"),
        ("missing test", "mod.py", "SCALE = 2", "SCALE = 3", "test_mod.py::test_gone"),
        ("no file", "mod.py", "SCALE = 2", "SCALE = 3", "test_none.py"),
        ("selects nothing", "mod.py", "SCALE = 2", "SCALE = 3", "test_mod.py -k nothing_here"),
        ("cannot import", "mod.py", "SCALE = 2", "SCALE = (", "test_mod.py::test_double"),
        ("crash", "mod.py", "return SCALE * x", "return SCALE * y", "test_mod.py::test_double"),
        ("stale line", "mod.py", "SCALE = 7", "SCALE = 3", "test_mod.py::test_double"),
    ]
    got = {name: v for name, _, v, _, _ in tool.run(breaks, root=tmp_path)}
    caught = ("wrong value", "a parametrised test", "by -k", "the file", "did not raise")
    assert {n: got[n] for n in caught} == dict.fromkeys(caught, "caught")
    assert got["no effect"] == got["another test"] == "MISSED"
    assert got["missing test"].startswith("error: pytest exit 4")  # pytest: not found
    assert got["no file"].startswith("error: pytest exit 4")
    assert got["selects nothing"] == "error: no tests collected"
    assert got["cannot import"].startswith("error: pytest exit ")  # a collection error
    assert got["crash"] == "error: crashed (NameError)"
    assert got["stale line"] == "error: code not found once in mod.py"
    assert (tmp_path / "mod.py").read_text() == MODULE  # every break undone


def test_the_committed_table_is_the_tools_output_for_its_breaks(tool):
    """``docs/break_checks.md`` names the commit it ran at and holds one row per break, in the
    tool's order and format, each caught."""
    text = (REPO / "docs" / "break_checks.md").read_text()
    head, _, body = text.partition("| behaviour broken |")
    commit = head.split("at commit ", 1)[1].split(":", 1)[0]
    assert head == tool.HEADER.format(commit=commit)
    assert len(commit.split()[0]) == 12
    results = []
    for name, rel, code, broken, test in tool.BREAKS:
        change = f"{rel}: `{' '.join(code.split())}` -> `{' '.join(broken.split())}`"
        results.append((name, test, "caught", 0.0, change))
    assert text == head + tool.table(results) + "\n"
