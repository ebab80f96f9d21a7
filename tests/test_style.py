"""Lint and format: ruff over the package, the tests, the benchmarks and the docs' Python
(config in pyproject.toml); and the user-facing text speaks of the software, not of its
making (no issue numbers, no paths outside the repository)."""

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
RUFF = Path(sys.executable).with_name("ruff")
TREES = ["src", "tests", "benchmarks", "workflow/scripts", "docs"]


def _ruff(*args, cwd=ROOT):
    return subprocess.run([str(RUFF), *args], cwd=cwd, capture_output=True, text=True, check=False)


def test_ruff_check_is_clean():
    result = _ruff("check", "--no-cache", *TREES)
    assert result.returncode == 0, result.stdout + result.stderr


def test_ruff_format_is_clean():
    result = _ruff("format", "--check", "--no-cache", *TREES)
    assert result.returncode == 0, result.stdout + result.stderr


def test_ruff_check_fails_on_a_finding(tmp_path):
    # the same configuration on a file with an unused import and a mutable default
    bad = tmp_path / "src" / "bad.py"
    bad.parent.mkdir()
    bad.write_text("import os\n\n\ndef f(x=[]):\n    return x\n")
    (tmp_path / "pyproject.toml").write_text((ROOT / "pyproject.toml").read_text())
    result = _ruff("check", "--no-cache", "src", cwd=tmp_path)
    assert result.returncode == 1
    assert "F401" in result.stdout and "B006" in result.stdout


# ------------------------------------------------------------------ user-facing text
#: what user-facing text must not hold: the project's issue numbers, and paths to files
#: outside the repository (the model is docs/model.md, the paper is cited by its title)
NOT_USER_FACING = {
    "an issue number": re.compile(r"issue [0-9]", re.IGNORECASE),
    "a path outside the repository": re.compile(r"\.\./shared|shared/(paper|MODEL)\.md"),
}


def user_facing_texts() -> dict[str, str]:
    """``{where: text}``: the README, the changelog, every page and example of the docs,
    the comment lines of the default config (the repository's config.yaml) and every
    docstring of the package."""
    texts = {name: (ROOT / name).read_text(encoding="utf-8") for name in ("README.md", "CHANGELOG.md")}
    docs = ROOT / "docs"
    for path in sorted([*docs.rglob("*.md"), *docs.rglob("*.rst"), *(docs / "examples").glob("*.py")]):
        if "auto_examples" not in path.parts and path.name != "sg_execution_times.rst":
            texts[str(path.relative_to(ROOT))] = path.read_text(encoding="utf-8")
    config = ROOT / "src" / "bbstudy" / "config" / "default.yaml"
    for number, line in enumerate(config.read_text(encoding="utf-8").splitlines(), 1):
        if "#" in line:
            texts[f"{config.relative_to(ROOT)}:{number}"] = line[line.index("#") :]
    for path in sorted((ROOT / "src").rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef):
                doc = ast.get_docstring(node, clean=False)
                if doc:
                    texts[f"{path.relative_to(ROOT)}:{getattr(node, 'lineno', 1)}"] = doc
    return texts


def offending(texts: dict[str, str]) -> list[str]:
    return [
        f"{where}: {what}: {match.group(0)!r}"
        for where, text in texts.items()
        for what, pattern in NOT_USER_FACING.items()
        for match in pattern.finditer(text)
    ]


def test_user_facing_text_speaks_of_the_software():
    texts = user_facing_texts()
    assert "docs/model.md" in texts and "README.md" in texts and len(texts) > 100
    found = offending(texts)
    assert not found, "\n".join(found)


@pytest.mark.parametrize(
    "text", ["fixed in Issue 16", "see issue 3, first part", "`../shared/MODEL.md`", "shared/paper.md"]
)
def test_the_text_check_finds_a_hit(text):
    assert offending({"x": f"some text, {text}."})


#: the most lines a function of the package may span (its signature and docstring included)
MAX_FUNCTION_LINES = 80
#: the functions still longer, each with why it is not split yet: the list only shrinks (a
#: function split below the limit must leave it, a new long one fails)
LONG_FUNCTIONS = {}


def _long_functions(root: Path) -> dict[str, int]:
    out = {}
    for path in sorted(root.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                lines = node.end_lineno - node.lineno + 1
                if lines > MAX_FUNCTION_LINES:
                    out[f"{path.relative_to(root.parent).as_posix()}:{node.name}"] = lines
    return out


def test_no_function_grows_past_the_limit():
    """A function longer than MAX_FUNCTION_LINES is one of LONG_FUNCTIONS (which only
    shrinks): a new one is split where the split names a real step."""
    found = _long_functions(ROOT / "src" / "bbstudy")
    new = sorted(set(found) - set(LONG_FUNCTIONS))
    assert not new, f"functions over {MAX_FUNCTION_LINES} lines: {', '.join(f'{k} ({found[k]})' for k in new)}"
    done = sorted(set(LONG_FUNCTIONS) - set(found))
    assert not done, f"no longer over {MAX_FUNCTION_LINES} lines, remove from LONG_FUNCTIONS: {', '.join(done)}"


def test_the_length_check_finds_a_long_function(tmp_path):
    package = tmp_path / "bbstudy"
    package.mkdir()
    body = "\n".join(f"    x{i} = {i}" for i in range(MAX_FUNCTION_LINES))
    (package / "long.py").write_text(f"def long():\n{body}\n")
    (package / "short.py").write_text("def short():\n    return 1\n")
    assert _long_functions(package) == {"bbstudy/long.py:long": MAX_FUNCTION_LINES + 1}
