"""The docs' own examples, as written.

Every command line of the project's programs in README.md and docs/*.md (fenced blocks and
`inline code` in the prose) is checked against the program it names: each --flag must be one the
program (or its subcommand) lists in --help, so a renamed or removed flag cannot linger in the
docs. The quick ones are run for real in a scratch directory: `refract scene explain`, `refract
trace` with --generate of at most 10^5 rays (the prism scene of docs/scenes.md among them), and
the Python examples of docs/python.md. Benchmarks, builds and renders are checked, not run (they
take minutes; CI runs the benchmark's quick path through scripts/main.sh).
"""

import pathlib
import re
import shlex
import subprocess

import numpy as np
import pytest

from conftest import ROOT

BUILD = ROOT / "build"
# Program as the docs write it -> the binary in the build tree.
PROGRAMS = {
    "refract": BUILD / "refract",
    "build/refract": BUILD / "refract",
    "build/bench/refract-bench": BUILD / "bench" / "refract-bench",
    "build/bench/effects/refract-bench-effects": BUILD / "bench" / "effects" / "refract-bench-effects",
    "build-render/examples/render/refract-render": BUILD / "examples" / "render" / "refract-render",
    "build-render/examples/render/refract-bench-bounces":
        BUILD / "examples" / "render" / "refract-bench-bounces",
}
SUBCOMMANDS = {"trace", "devices", "accuracy", "scene", "tune"}


def _documents():
    return [ROOT / "README.md"] + sorted((ROOT / "docs").glob("*.md"))


def _commands():
    """(document, line) of every command of a project program the docs give."""
    found = []
    for doc in _documents():
        text = doc.read_text()
        blocks = [m.group(2) for m in re.finditer(r"```(\w*)\n(.*?)```", text, re.S)
                  if m.group(1) in ("", "sh", "bash")]
        inline = re.findall(r"`([^`\n]+)`", re.sub(r"```.*?```", "", text, flags=re.S))
        candidates = []
        for block in blocks:
            candidates += re.sub(r"\\\n\s*", " ", block).splitlines()
        candidates += inline
        for line in candidates:
            line = line.split(" #")[0].strip()
            for prefix in ("$ ", "/usr/bin/time -f \"%e s %M KB\" "):
                if line.startswith(prefix):
                    line = line[len(prefix):]
            try:
                words = shlex.split(line)
            except ValueError:
                continue
            if words and words[0] in PROGRAMS and len(words) > 1:
                found.append((doc.relative_to(ROOT).as_posix(), line))
    return found


_help_cache = {}


def _flags_of(program, subcommand):
    key = (program, subcommand)
    if key not in _help_cache:
        binary = PROGRAMS[program]
        args = [str(binary)] + ([subcommand] if subcommand else []) + ["--help"]
        if subcommand == "scene":
            args = [str(binary), "scene", "explain", "--help"]
        text = subprocess.run(args, capture_output=True, text=True, timeout=60).stdout
        _help_cache[key] = set(re.findall(r"--[a-z0-9][a-z0-9-]*", text))
    return _help_cache[key]


COMMANDS = _commands()


def test_the_docs_give_commands():
    programs = {shlex.split(line)[0] for _, line in COMMANDS}
    assert {"refract", "build/refract", "build/bench/refract-bench"} & programs, COMMANDS[:5]
    assert len(COMMANDS) > 20, COMMANDS


@pytest.mark.parametrize("doc,line", COMMANDS, ids=[f"{d}:{l[:60]}" for d, l in COMMANDS])
def test_every_flag_of_a_documented_command_exists(doc, line):
    words = shlex.split(line)
    program = words[0]
    if not PROGRAMS[program].exists():
        pytest.skip(f"{PROGRAMS[program]} is not built")
    sub = words[1] if program.endswith("refract") and words[1] in SUBCOMMANDS else None
    known = _flags_of(program, sub)
    # Placeholders the docs write in capitals or brackets (--precisions LIST, [--json]) are
    # flags too; values that look like flags do not occur.
    used = {w.split("=")[0].strip("[]|") for w in words[1:] if w.lstrip("[").startswith("--")}
    used = {u for u in used if re.fullmatch(r"--[a-z0-9][a-z0-9-]*", u)}
    unknown = sorted(used - known - {"--help", "--version"})
    assert not unknown, f"{doc}: `{line}` uses {unknown}, which {program} {sub or ''} does not take"


def _quick(line):
    words = shlex.split(line)
    if words[0] not in ("refract", "build/refract") or len(words) < 2:
        return False
    # A synopsis (`refract scene explain FILE [--json]`, `--method heckbert|whitted`) is checked
    # for its flags, not run.
    if any(re.fullmatch(r"\[.*|.*\]|[A-Z][A-Z0-9_]*(\.[a-z]+)?|.*\|.*", w) for w in words[1:]):
        return False
    if words[1] == "scene":
        return True
    if words[1] != "trace" or "--generate" not in words:
        return False
    n = words[words.index("--generate") + 1]
    return n.isdigit() and int(n) <= 100000 and not any(w.endswith(".npy") for w in words)


@pytest.mark.parametrize("doc,line", [c for c in COMMANDS if _quick(c[1])],
                         ids=[f"{d}:{l[:60]}" for d, l in COMMANDS if _quick(l)])
def test_quick_documented_commands_run(doc, line, tmp_path):
    """Run as written, in a scratch directory where the docs' scene files are at hand (a file
    the line names from the repository, or the prism scene of docs/scenes.md saved as
    prism.json, as the text says)."""
    words = shlex.split(line)
    scenes = (ROOT / "docs" / "scenes.md").read_text()
    prism = re.search(r"```json\n(.*?)```", scenes, re.S).group(1)
    (tmp_path / "prism.json").write_text(prism)
    for k, w in enumerate(words):
        if (ROOT / w).exists() and not w.startswith("-"):
            words[k] = str(ROOT / w)
    if any(w.endswith(".json") and not pathlib.Path(w).is_absolute() and
           not (tmp_path / w).exists() for w in words):
        pytest.skip(f"`{line}` names a file the docs do not give")
    words[0] = str(BUILD / "refract")
    r = subprocess.run(words, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, f"{doc}: `{line}` exited {r.returncode}: {r.stderr}"


def test_python_examples_run():
    text = (ROOT / "docs" / "python.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert blocks
    for block in blocks:
        scope = {"np": np}
        exec(compile(block, "docs/python.md", "exec"), scope)  # noqa: S102 (the docs' own code)
