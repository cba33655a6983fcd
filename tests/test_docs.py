"""Every ```python block of README.md and docs/*.md runs as written.

The blocks of one file run in order in one namespace, in a fresh interpreter and a fresh
temporary working directory, so a snippet may use what an earlier snippet of the same file
defined but nothing else, not even a module another page imported. Blocks
that show output or are not meant to run are fenced as something else (``text``, ``bash``,
``pycon``, ``rust``). A file whose snippets read the shared real data names it through
``LSOSLAM_DATA``; it is skipped when that folder is absent, as is a file that records with
rerun when the ``viz`` extra is not installed.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import traceback
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
DATA = Path(os.environ.get("LSOSLAM_DATA", ROOT.parent / "shared" / "data"))
README_LIMIT = 13_000  # bytes: the README is one screen's worth; the rest lives in docs/

_FENCE = re.compile(r"^```(\S*)\s*$")
_LINK = re.compile(r"\]\(([^)#\s]*)(?:#([^)\s]*))?\)")


def fenced_blocks(text: str) -> list[tuple[str, int, str]]:
    """``(language, first line number, source)`` of each fenced block, in order.

    Raises ``ValueError`` on a fence that is never closed.
    """
    blocks, lang, start, body = [], None, 0, []
    for number, line in enumerate(text.splitlines(), start=1):
        m = _FENCE.match(line)
        if lang is None:
            if m:
                lang, start, body = m.group(1), number + 1, []
        elif line.rstrip() == "```":
            blocks.append((lang, start, "\n".join(body) + "\n"))
            lang = None
        else:
            body.append(line)
    if lang is not None:
        raise ValueError(f"a fence opened at line {start - 1} is never closed")
    return blocks


def python_blocks(path: Path) -> list[tuple[int, str]]:
    return [(line, src) for lang, line, src in fenced_blocks(path.read_text()) if lang == "python"]


def test_the_pages_exist():
    names = {p.name for p in PAGES}
    assert {"README.md", "algorithms.md", "paper-experiment.md", "reference-limits.md", "architecture.md"} <= names
    assert python_blocks(ROOT / "README.md"), "the README's quick start has no python block"


def test_the_parser_sees_every_block():
    text = "a\n```python\nx = 1\n```\n```text\nout\n```\n```\nplain\n```\n"
    assert fenced_blocks(text) == [("python", 3, "x = 1\n"), ("text", 6, "out\n"), ("", 9, "plain\n")]
    with pytest.raises(ValueError, match="never closed"):
        fenced_blocks("```python\nx = 1\n")


@pytest.mark.parametrize("path", PAGES, ids=[p.name for p in PAGES])
def test_every_fence_names_its_language(path):
    # An unlabelled fence would silently escape execution: say python, or what it is instead.
    unlabelled = [line - 1 for lang, line, _ in fenced_blocks(path.read_text()) if not lang]
    assert not unlabelled, f"{path.name}: fences without a language at lines {unlabelled}"


def anchors(path: Path) -> set[str]:
    """GitHub's anchors for the headings of a Markdown file (outside code blocks)."""
    text = re.sub(r"^```.*?^```", "", path.read_text(), flags=re.S | re.M)
    headings = re.findall(r"^#+\s+(.*?)\s*$", text, flags=re.M)
    return {re.sub(r"[^\w\- ]", "", h.lower()).replace(" ", "-") for h in headings}


def test_anchors_follow_github():
    assert "the-swarms-parameters" in anchors(ROOT / "docs" / "paper-experiment.md")


@pytest.mark.parametrize("path", PAGES, ids=[p.name for p in PAGES])
def test_relative_links_resolve(path):
    missing = []
    for target, anchor in _LINK.findall(path.read_text()):
        if "://" in target or target.startswith("mailto:"):
            continue
        file = (path.parent / target) if target else path
        if not file.exists():
            missing.append(target)
        elif anchor and file.suffix == ".md" and anchor not in anchors(file):
            missing.append(f"{target}#{anchor}")
    assert not missing, f"{path.name}: links to missing files or headings {missing}"


def test_readme_is_one_screen():
    size = len((ROOT / "README.md").read_bytes())
    assert size <= README_LIMIT, f"README.md is {size} bytes; move detail to docs/"


# Pages with something to run (a page of prose and commands only has no snippet test).
RUNNABLE = [p for p in PAGES if python_blocks(p)]


def run_page(path: Path) -> None:
    """Execute the python blocks of ``path`` in order in one namespace (the current working
    directory is the caller's); a failing block exits with its traceback and status 1."""
    namespace: dict = {"__name__": f"docs:{path.name}"}
    for line, src in python_blocks(path):
        # Padding keeps the file's own line numbers in a traceback.
        code = compile("\n" * (line - 1) + src, str(path), "exec")
        try:
            exec(code, namespace)
        except Exception:
            sys.stderr.write(f"{path.name}, the block starting at line {line}:\n{traceback.format_exc()}")
            raise SystemExit(1) from None


@pytest.mark.parametrize("path", RUNNABLE, ids=[p.name for p in RUNNABLE])
def test_snippets_run(path, tmp_path):
    # Each page in a fresh interpreter, as a reader would run it: nothing an earlier page
    # imported or defined (a loaded submodule, a variable) can make a later page pass.
    blocks = python_blocks(path)
    env = {**os.environ, "MPLBACKEND": "Agg"}
    if any("LSOSLAM_DATA" in src for _, src in blocks):
        assert DATA.is_dir(), f"{path.name} reads the shared data, not found at {DATA} (set LSOSLAM_DATA)"
        env["LSOSLAM_DATA"] = str(DATA)
    if any("from lsoslam.viz import rerun" in src for _, src in blocks):
        pytest.importorskip("rerun", reason="the rerun snippets need the viz extra")
    done = subprocess.run([sys.executable, __file__, str(path)], cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=1800)
    if done.returncode != 0:
        pytest.fail(done.stderr[-6000:], pytrace=False)


def test_a_page_does_not_see_what_another_defined(tmp_path):
    (tmp_path / "a.md").write_text("```python\nimport lsoslam.smoother\nshared = 1\n```\n")
    (tmp_path / "b.md").write_text("```python\nprint(shared)\n```\n")
    (tmp_path / "c.md").write_text("```python\nimport lsoslam\nlsoslam.smoother.smooth\n```\n")
    runs = [subprocess.run([sys.executable, __file__, str(tmp_path / n)], cwd=tmp_path, capture_output=True, text=True, timeout=300)
            for n in ("a.md", "b.md", "c.md")]
    assert [r.returncode for r in runs] == [0, 1, 0], [r.stderr for r in runs]
    assert "NameError" in runs[1].stderr and "b.md, the block starting at line 2" in runs[1].stderr


if __name__ == "__main__":
    # `python tests/test_docs.py PAGE`: what test_snippets_run runs in a fresh interpreter.
    run_page(Path(sys.argv[1]))
