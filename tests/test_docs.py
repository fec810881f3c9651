"""The docs site: its generated reference against the code, and the code blocks of the README
and of the pages a user copies from (home, getting started, the how-to guides).

- Reference (``docs/_gen/reference.py``): every template hardpoint and bushing, config key,
  output, command option and public name is on its page; the units and meanings of the
  config keys (``docs/_gen/config_keys.py``) cover exactly the keys the parsers read.
- Hand-written text cannot drift from the code unseen: every output-like name in backticks
  is a registered output (or a CSV column of one), every ``--option`` named with a command
  is one of that command's options.
- Python blocks run, page by page in one namespace (in a scratch folder holding links to
  ``configs/`` and ``data/``); command blocks are parsed by the command's own argument
  parser (and the files they name must exist); TOML blocks are parsed.
- The rendered notebooks (``docs/notebooks/``) are executed copies of ``notebooks/``.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shlex
import sys
import tomllib
import warnings
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
sys.path.insert(0, str(DOCS / "_gen"))

import config_keys  # noqa: E402
import reference  # noqa: E402

# The pages whose code blocks a user runs as they stand.
CODE_PAGES = [ROOT / "README.md", DOCS / "index.md", DOCS / "getting-started.md"] + sorted(
    (DOCS / "guides").glob("*.md")
)
# Every hand-written page (the reference pages are generated, not files).
TEXT_PAGES = [ROOT / "README.md"] + sorted(p for p in DOCS.rglob("*.md") if "_gen" not in p.parts)


def code_blocks(path: Path) -> list:
    """``[(language, first line number, text)]`` of the fenced code blocks of a page."""
    out, lang, start, buf = [], None, 0, []
    for i, line in enumerate(path.read_text().splitlines(), start=1):
        if lang is None and line.startswith("```"):
            lang, start, buf = line[3:].strip() or "text", i + 1, []
        elif lang is not None and line.startswith("```"):
            out.append((lang, start, "\n".join(buf) + "\n"))
            lang = None
        elif lang is not None:
            buf.append(line)
    assert lang is None, f"{path}: a code block is not closed"
    return out


def _rel(p: Path) -> str:
    return str(p.relative_to(ROOT))


# -- the generated reference ------------------------------------------------------------------


@pytest.fixture(scope="module")
def schema():
    return reference.config_schema()


def test_every_config_key_has_its_unit_and_meaning(schema):
    read = {
        (kind, table, key)
        for kind, tables in schema.items()
        for table, keys in tables.items()
        for key in keys
    }
    documented = {(kind, t, k) for kind, d in config_keys.KEYS.items() for (t, k) in d}
    assert read - documented == set(), "read by the parsers, not in docs/_gen/config_keys.py"
    assert documented - read == set(), "in docs/_gen/config_keys.py, not read by the parsers"
    tables = {(kind, t) for kind, d in schema.items() for t in d}
    assert set(config_keys.TABLES) <= tables, set(config_keys.TABLES) - tables


def test_config_page_lists_every_table_and_key(schema):
    page = reference.config_page(schema)
    for tables in schema.values():
        for table, keys in tables.items():
            assert f"`{table}`" in page, table
            for key in keys:
                assert f"| `{key}` |" in page, (table, key)
    # What the parsers check is on the page: a default, a range and the choices of a key.
    assert "| `loaded_radius` | number | mm | required | > 0 |" in page
    assert "`lbfgs`, `adam`" in page and "| `smoothing` | number | mm | 1 | >= 0 |" in page


def test_config_reference_covers_the_optional_tables(schema):
    # docs/_gen/extra.toml makes the parsers read the tables no shipped config has.
    for table in ("[[loadcase]]", "[loadcase.loads]", "[hardpoints_right]", "[[optimize.box]]"):
        assert table in schema["config"], table


def test_templates_page_lists_every_hardpoint_bushing_and_element():
    from jaxsusp import TEMPLATES

    page = reference.templates_page()
    for name, spec in TEMPLATES.items():
        section = page.split(f"## `{name}`")[1].split("\n## ")[0]
        for p in spec.hardpoints + spec.optional_hardpoints:
            assert f"| `{p}` |" in section, (name, p)
        for b in spec.bushings:
            assert f"`{b}`" in section, (name, b)
        assert "- elements, " in section and "- joints, " in section, name


def test_outputs_page_lists_every_output():
    from jaxsusp._outputs import OUTPUTS

    page = reference.outputs_page()
    for o in OUTPUTS:
        assert f"| `{o.key}` | {reference._md(o.unit)} | {reference._md(o.source)} |" in page, o.key
        assert o.source, o.key


def test_cli_page_lists_every_option():
    page = reference.cli_page()
    for name, parser in reference.parsers().items():
        section = page.split(f"## `{name}`")[1].split("\n## ")[0]
        for action in parser._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            for opt in action.option_strings:
                assert f"`{opt}`" in section, (name, opt)
            if not action.option_strings:
                assert f"`{action.metavar or action.dest}`" in section, (name, action.dest)


def test_api_page_documents_every_public_name():
    import jaxsusp

    page = reference.api_page()
    for name, module in jaxsusp._API.items():
        assert f"::: jaxsusp.{module.lstrip('.')}.{name}\n" in page, name
    for name in ("Evaluator", "unit_samples", "rows", "Study"):  # jaxsusp.doe's API
        assert f"::: jaxsusp._doe.{name}\n" in page, name


# -- hand-written text against the code -------------------------------------------------------

_UNIT_SUFFIX = re.compile(
    r"^(?:left_|right_|axle_)?([a-z0-9_]+?_(?:deg|mm|N|Nm|pct|Nmm_per_deg|deg_per_[a-zA-Z]+|"
    r"mm_per_[a-zA-Z]+|N_per_[a-zA-Z]+))$"
)


def _known_names() -> set:
    """Names a page may write in backticks that end like an output: the outputs and the
    config keys."""
    from jaxsusp._outputs import OUTPUTS

    names = {o.key for o in OUTPUTS}
    names |= {k for d in config_keys.KEYS.values() for (_, k) in d}
    return names


# Columns and names that end like an output but are not one (each is defined where it is used).
NOT_OUTPUTS = {
    "held_rack_force_change_N",
    "eq10_rack_force_change_N",
    "sim_rz_change_deg",
    "eq15_rz_change_deg",
    "braking_force_N",
    "lateral_force_N",
}


def test_output_names_in_the_text_are_registered():
    known = _known_names()
    bad = []
    for page in TEXT_PAGES:
        text = page.read_text()
        for name in re.findall(r"`([a-zA-Z0-9_]+)`", text):
            m = _UNIT_SUFFIX.match(name)
            if not m or name in NOT_OUTPUTS:
                continue
            base = m.group(1)
            if base not in known and name not in known and not base.endswith("_input"):
                bad.append((_rel(page), name))
    assert not bad, f"named in the docs, not an output or config key: {sorted(set(bad))}"


def test_options_in_the_text_exist():
    parsers = reference.parsers()
    options = {
        name: {o for a in p._actions for o in a.option_strings} for name, p in parsers.items()
    }
    bad = []
    for page in TEXT_PAGES:
        for m in re.finditer(r"jaxsusp[. ]([a-z]+)\b([^`\n]*)", page.read_text()):
            cmd, rest = m.group(1), m.group(2)
            if cmd not in options:
                continue
            for opt in re.findall(r"(?<![\w-])(--[a-z][a-z0-9-]*)", rest):
                if opt not in options[cmd]:
                    bad.append((_rel(page), cmd, opt))
    assert not bad, f"options named in the docs that the command does not have: {bad}"


def test_linked_files_exist_and_are_in_the_site():
    # mkdocs leaves folders named templates/ out of the site (a theme folder), saying so only
    # at INFO level: such an image would be missing from the built pages.
    bad = []
    for page in TEXT_PAGES:
        for target in re.findall(
            r"\]\(([^)#:\s]+\.(?:png|gif|svg|md|ipynb))(?:#[^)]*)?\)", page.read_text()
        ):
            path = (page.parent / target).resolve()
            generated = path.is_relative_to(DOCS) and str(path.relative_to(DOCS)) in reference.PAGES
            if not path.exists() and not generated:
                bad.append((_rel(page), target, "missing"))
            elif page.is_relative_to(DOCS) and "templates" in path.relative_to(DOCS).parts[:-1]:
                bad.append((_rel(page), target, "in a templates/ folder"))
    assert not bad, bad


# -- code blocks ------------------------------------------------------------------------------


def _commands(text: str):
    """The commands of a shell block: continuation lines joined, comments dropped, ``&&``
    chains split."""
    text = text.replace("\\\n", " ")
    for line in text.splitlines():
        line = line.split(" #")[0].strip().removesuffix("&").strip()  # `cmd &`: in the background
        if not line or line.startswith("#"):
            continue
        for cmd in line.split("&&"):
            yield shlex.split(cmd)


def _extras() -> set:
    data = tomllib.loads((ROOT / "pyproject.toml").read_text())
    return set(data["project"]["optional-dependencies"])


def _check_command(argv: list) -> str | None:
    """What is wrong with one documented command, or None."""
    parsers = reference.parsers()
    if argv[:4] == ["python", "-m", "pip", "install"]:
        for spec in argv[4:]:
            m = re.match(r"^\.(?:\[([a-z,]+)\])?$", spec)
            if spec in ("-e", "-q"):
                continue
            if not m:
                return f"pip installs {spec!r}, not the project"
            missing = set((m.group(1) or "").split(",")) - _extras() - {""}
            if missing:
                return f"no extra {sorted(missing)} in pyproject.toml"
        return None
    if argv[:2] == ["python", "-m"] and argv[2].startswith("jaxsusp"):
        head = argv[2].split(".", 1)
        name, args = (head[1], argv[3:]) if len(head) == 2 else (argv[3], argv[4:])
    elif argv[0] == "jaxsusp" or argv[0].startswith("jaxsusp-"):
        name, args = (argv[1], argv[2:]) if argv[0] == "jaxsusp" else (argv[0][8:], argv[1:])
    elif argv[:3] == ["python", "-m", "pytest"] or argv[:3] == ["python", "-m", "benchmarks"]:
        return None
    elif argv[0] == "python" and argv[1].endswith(".py"):
        return None if (ROOT / argv[1]).is_file() else f"no file {argv[1]}"
    elif argv[0] in ("mkdocs", "jupyter", "jupytext", "cd", "git"):
        return None
    else:
        return f"not a command of the project: {' '.join(argv)}"
    if args in (["--help"], ["-h"]):
        return None
    if name not in parsers:
        return f"no command {name!r}"
    try:
        parsers[name].parse_args(args)
    except SystemExit:
        return f"{name} does not take {' '.join(args)!r}"
    for a in args:
        if re.match(r"^(configs|data)/", a) and not (ROOT / a).exists():
            return f"no file {a}"
    return None


@pytest.mark.parametrize("page", CODE_PAGES, ids=_rel)
def test_command_and_toml_blocks(page, capsys):
    bad = []
    for lang, line, text in code_blocks(page):
        if lang in ("bash", "sh", "console"):
            for argv in _commands(text):
                if (why := _check_command(argv)) is not None:
                    bad.append(f"{_rel(page)}:{line}: {why}")
        elif lang == "toml":
            try:
                tomllib.loads(text)
            except tomllib.TOMLDecodeError as exc:
                bad.append(f"{_rel(page)}:{line}: not valid TOML: {exc}")
    capsys.readouterr()  # argparse's messages of a bad command
    assert not bad, "\n".join(bad)


PY_PAGES = [p for p in CODE_PAGES if any(lang == "python" for lang, _, _ in code_blocks(p))]


@pytest.fixture
def scratch(tmp_path, monkeypatch):
    """A folder with ``configs/`` and ``data/`` as in the repository, as the working
    directory: what a page's code writes stays there."""
    for name in ("configs", "data"):
        (tmp_path / name).symlink_to(ROOT / name)
    monkeypatch.chdir(tmp_path)
    return tmp_path


@pytest.mark.slow
@pytest.mark.parametrize("page", PY_PAGES, ids=_rel)
def test_python_blocks_run(page, scratch):
    import jax
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    import jaxsusp

    cache = jax.config.jax_compilation_cache_dir
    env = os.environ.get("XLA_FLAGS")
    ns = {"__name__": "__main__"}
    try:
        with warnings.catch_warnings(record=True) as seen:
            # The warnings a page says its code gives (a Chrono import's note) are shown to a
            # user, not raised; any other warning still fails the test.
            warnings.simplefilter("error")
            warnings.simplefilter("always", jaxsusp.ChronoWarning)
            for lang, line, text in code_blocks(page):
                if lang != "python":
                    continue
                exec(compile(text, f"{_rel(page)}:{line}", "exec"), ns)
                plt.close("all")
        assert all(issubclass(w.category, jaxsusp.ChronoWarning) for w in seen), seen
    finally:
        # A page may turn the persistent cache on or set XLA_FLAGS for a new process.
        jax.config.update("jax_compilation_cache_dir", cache)
        if env is None:
            os.environ.pop("XLA_FLAGS", None)
        else:
            os.environ["XLA_FLAGS"] = env


# -- the rendered notebooks -------------------------------------------------------------------


def _code_cells(path: Path) -> list:
    nb = json.loads(path.read_text())
    return ["".join(c["source"]) for c in nb["cells"] if c["cell_type"] == "code"]


@pytest.mark.parametrize(
    "name", sorted(p.name for p in (ROOT / "notebooks").glob("[0-9][0-9]_*.ipynb"))
)
def test_rendered_notebook_is_an_executed_copy(name):
    rendered = DOCS / "notebooks" / name
    assert rendered.is_file(), f"{name} is not rendered: python docs/_gen/notebooks.py {name[:2]}"
    assert _code_cells(rendered) == _code_cells(ROOT / "notebooks" / name), (
        f"docs/notebooks/{name} is not the notebook as it is now: python docs/_gen/notebooks.py"
    )
    nb = json.loads(rendered.read_text())
    cells = [c for c in nb["cells"] if c["cell_type"] == "code"]
    assert all(c.get("execution_count") for c in cells), "not executed top to bottom"
    assert sum(len(c.get("outputs", [])) for c in cells) >= len(cells) // 2
    assert not any(o.get("output_type") == "error" for c in cells for o in c.get("outputs", []))
