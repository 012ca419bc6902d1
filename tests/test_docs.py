"""The user guide holds in a fresh clone: every repository path the README, docs/ and the code's
docstrings cite exists, the README's command lines parse with the CLI's own argparse, the README is
a guide (under 400 lines), nothing points outside the repository, docs/layout.md names every module,
and docs/api.md's worked example runs."""
from __future__ import annotations

import re
import shlex
import subprocess
from pathlib import Path

import pytest

from tools.commands.cli import build_parser

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = sorted((ROOT / "docs").glob("*.md"))
SOURCE_DIRS = ("bus", "flightsw", "plant", "tools")
README_MAX_LINES = 400
PENDING_PAGES: set[str] = set()      # pages linked before they exist (none now)
#: Paths a run or a build creates (git-ignored), cited as where to look, not as sources.
GENERATED = ("flightsw/wheel/c/build", "out/")
# a repository path: a top folder of the tree, then path characters (globs allowed)
PATH = re.compile(r"(?<![\w./-])((?:bus|flightsw|plant|tools|tests|docs|\.ci)/[\w.*/-]*[\w*/])")
LINK = re.compile(r"\]\(([^)#\s]+)(?:#[^)]*)?\)")
OUTSIDE = "../" + "shared"          # split so this file does not match itself


def tracked_files() -> list[Path]:
    try:
        out = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True,
                             timeout=30).stdout.split()
        return [ROOT / f for f in out]
    except (OSError, subprocess.SubprocessError):        # not a git checkout (an sdist): the tree
        return [p for p in ROOT.rglob("*") if p.is_file() and ".venv" not in p.parts and ".git" not in p.parts]


def exists(rel: str) -> bool:
    rel = rel.rstrip(".")
    if rel.startswith(GENERATED) or rel in PENDING_PAGES:
        return True
    if "*" in rel:
        return any(ROOT.glob(rel))
    return (ROOT / rel).exists()


def cited_paths(text: str) -> set[str]:
    return {m.group(1) for m in PATH.finditer(text)}


def docstring_text(py: Path) -> str:
    """Every docstring and comment of a module (what a reader is sent to look at)."""
    import ast
    import io
    import tokenize
    src = py.read_text(encoding="utf-8")
    parts = [ast.get_docstring(n) or "" for n in ast.walk(ast.parse(src))
             if isinstance(n, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef))]
    parts += [t.string for t in tokenize.generate_tokens(io.StringIO(src).readline) if t.type == tokenize.COMMENT]
    return "\n".join(parts)


def test_the_readme_is_a_guide_under_400_lines():
    lines = README.read_text(encoding="utf-8").splitlines()
    assert len(lines) < README_MAX_LINES, f"README.md has {len(lines)} lines; keep it under {README_MAX_LINES}"
    history = [l for l in lines if re.search(r"this stop|previous stop|\bissue \d+|\bcommit [0-9a-f]{7}", l)]
    assert not history, f"development history in the README (it belongs to git): {history[:3]}"


def test_the_quick_start_first_block_is_make_sim_then_make_test():
    text = README.read_text(encoding="utf-8")
    quick = text[text.index("## Quick start"):]
    block = quick[quick.index("```"):].split("```")[1]
    assert [l.strip() for l in block.splitlines()[1:] if l.strip()] == ["make sim", "make test"]


def test_nothing_tracked_points_outside_the_repository():
    offenders = []
    for f in tracked_files():
        try:
            if OUTSIDE in f.read_text(encoding="utf-8", errors="ignore"):
                offenders.append(f.relative_to(ROOT).as_posix())
        except OSError:
            continue
    assert not offenders, f"{OUTSIDE} is cited in {offenders}: a clone does not have it"


def test_every_path_the_readme_and_docs_cite_exists():
    missing = []
    for page in [README, *DOCS]:
        text = page.read_text(encoding="utf-8")
        for rel in cited_paths(text):
            if not exists(rel):
                missing.append(f"{page.name}: {rel}")
        for target in LINK.findall(text):
            if "://" in target or target.startswith("mailto:"):
                continue
            rel = (page.parent / target).resolve().relative_to(ROOT).as_posix()
            if not exists(rel):
                missing.append(f"{page.name}: link {target}")
    assert not missing, "cited but not in the repository: " + "; ".join(sorted(missing))


def test_every_path_the_code_docstrings_cite_exists():
    missing = []
    for top in SOURCE_DIRS:
        for py in sorted((ROOT / top).rglob("*.py")):
            for rel in cited_paths(docstring_text(py)):
                if not exists(rel):
                    missing.append(f"{py.relative_to(ROOT)}: {rel}")
    assert not missing, "docstrings cite paths the repository does not have: " + "; ".join(sorted(missing))


def readme_commands() -> list[str]:
    """The `adcs ...` lines of the README's shell blocks, without comments and trailing `&`."""
    text = README.read_text(encoding="utf-8")
    blocks = re.findall(r"```(?:sh|shell|bash|console)\n(.*?)```", text, flags=re.S)
    out = []
    for block in blocks:
        for line in block.splitlines():
            line = line.split(" #", 1)[0].strip().rstrip("&").strip()
            if line.startswith("adcs "):
                out.append(line)
    return out


def test_the_readme_shows_commands():
    assert len(readme_commands()) >= 10


@pytest.mark.parametrize("line", readme_commands())
def test_each_readme_command_parses_with_the_cli(line):
    parser = build_parser()
    try:
        args = parser.parse_args(shlex.split(line)[1:])
    except SystemExit as exc:
        pytest.fail(f"README command does not parse ({exc.code}): {line}")
    assert callable(args.func)


def test_readme_make_targets_exist():
    text = README.read_text(encoding="utf-8")
    targets = set(re.findall(r"^([a-z]+):", (ROOT / "Makefile").read_text(), flags=re.M))
    used = set(re.findall(r"`make ([a-z]+)", text))
    assert used and used <= targets, f"README names make targets the Makefile lacks: {used - targets}"


def test_layout_names_every_package_folder_and_module():
    table = (ROOT / "docs" / "layout.md").read_text(encoding="utf-8")
    missing = []
    for top in SOURCE_DIRS:
        for py in sorted(ROOT.joinpath(top).rglob("*.py")):
            rel = py.relative_to(ROOT)
            if py.name == "__init__.py":
                if f"`{rel.parent.as_posix()}/`" not in table:
                    missing.append(f"`{rel.parent.as_posix()}/`")
            elif f"`{py.name}`" not in table:
                missing.append(rel.as_posix())
    assert not missing, f"docs/layout.md does not name: {', '.join(missing)}"


def test_the_api_page_example_runs(tmp_path, monkeypatch, capsys):
    """docs/api.md's worked example, as a reader would paste it, with a short DURATION."""
    text = (ROOT / "docs" / "api.md").read_text(encoding="utf-8")
    code = re.findall(r"```python\n(.*?)```", text, flags=re.S)[0]
    assert "DURATION = " in code
    code = re.sub(r"^DURATION = [0-9.]+", "DURATION = 12.0", code, count=1, flags=re.M)
    monkeypatch.chdir(tmp_path)
    exec(compile(code, "docs/api.md", "exec"), {"__name__": "docs_api_example"})
    out = capsys.readouterr().out
    assert "12 s simulated" in out and "rate estimate error" in out
