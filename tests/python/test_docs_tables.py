"""The docs' generated tables match the results they come from: `scripts/docs_tables.py check`
fails, naming the file and the block, where a block between <!-- NAME:begin --> and
<!-- NAME:end --> differs from what `scripts/docs_tables.py write` makes of docs/results/."""

import shutil
import subprocess
import sys

from conftest import ROOT

def run(*args, cwd=ROOT):
    return subprocess.run([sys.executable, str(cwd / "scripts" / "docs_tables.py"), *args],
                          cwd=cwd, capture_output=True, text=True, timeout=120)


def test_generated_blocks_match_the_results():
    r = run("check")
    assert r.returncode == 0, r.stderr


def test_a_number_edited_by_hand_is_caught(tmp_path):
    """A copy of the docs with one digit of a generated table changed fails the check, which
    names the file and the block. (Outside a git checkout the dates that come from git differ,
    so the copy's other findings are taken as they are before the edit.)"""
    for part in ("README.md", "docs", "scripts", "bench"):
        src = ROOT / part
        if src.is_dir():
            shutil.copytree(src, tmp_path / part, ignore=shutil.ignore_patterns("*.png"))
        else:
            shutil.copy(src, tmp_path / part)
    before = set(run("check", cwd=tmp_path).stderr.splitlines())
    doc = tmp_path / "docs" / "accuracy.md"
    text = doc.read_text()
    begin = text.index("<!-- accuracy-summary:begin -->")
    row = text.index("| heckbert | stable | float |", begin)
    cell = text.index(" | ", row + len("| heckbert | stable | float |")) + 3
    digit = next(i for i in range(cell, cell + 20) if text[i].isdigit())
    changed = text[:digit] + str((int(text[digit]) + 1) % 10) + text[digit + 1:]
    doc.write_text(changed)
    r = run("check", cwd=tmp_path)
    assert r.returncode == 1, r.stderr
    new = set(r.stderr.splitlines()) - before
    assert any("docs/accuracy.md: block `accuracy-summary` differs" in line for line in new), new
