"""The reference pages of the docs site, generated from the code (never retyped).

``docs/_gen/pages.py`` (run by mkdocs-gen-files during ``mkdocs build``) writes each page of
:data:`PAGES` from these functions; ``tests/test_docs.py`` checks that every registry entry
(template hardpoint, config key, output, command option, public name) is on its page.

- :func:`api_page`: the public API, from ``jaxsusp._API`` (mkdocstrings renders the
  docstrings);
- :func:`templates_page`: every template's hardpoints (with their meaning), bushings and the
  bodies, joints and elements of an axle built from it;
- :func:`config_page`: every config table and key, read from the parsers themselves while they
  load the shipped configs (:func:`jaxsusp._config.recording`), with the unit and meaning of
  :mod:`config_keys`;
- :func:`outputs_page`: every reported value, from ``jaxsusp._outputs.OUTPUTS``;
- :func:`cli_page`: every command's options, from its argument parser.
"""

from __future__ import annotations

import argparse
import glob
import importlib
import re
import sys
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
if str(Path(__file__).resolve().parent) not in sys.path:
    sys.path.insert(0, str(Path(__file__).resolve().parent))

import config_keys  # noqa: E402  (the units and meanings of the config keys)

# The configs the config reference is read from: the shipped ones, the tables they do not use
# (extra.toml), and the K&C rig data mapping of the fit.
CONFIGS = sorted(glob.glob(str(ROOT / "configs" / "*.toml"))) + [
    str(ROOT / "docs" / "_gen" / "extra.toml")
]
KC_DATA = ROOT / "data" / "knc" / "multilink_front"


def _md(text: str) -> str:
    """`text` safe in a Markdown table cell."""
    return " ".join(str(text).split()).replace("|", "\\|")


# -- API --------------------------------------------------------------------------------------


# The API page's order of modules: the pipeline's (config -> model -> equilibrium -> C ->
# values -> load cases -> design studies -> figures); a module not named here comes last.
PIPELINE = (
    "templates",
    "_model",
    "_inputs",
    "_equilibrium",
    "_compliance",
    "_characteristics",
    "_outputs",
    "_loadcases",
    "_continuation",
    "_eq10_15",
    "_batch",
    "_objective",
    "_optimize",
    "_sensitivity",
    "_kcdata",
    "_fit",
    "_plots",
    "_view",
    "_config",
    "_precision",
    "_xla",
    "_plausibility",
    "_chrono",
)


def api_groups() -> dict:
    """Defining module -> public names of ``jaxsusp`` (``jaxsusp._API``), in pipeline order."""
    import jaxsusp

    groups: dict = {}
    for name, module in jaxsusp._API.items():
        groups.setdefault(module.lstrip("."), []).append(name)
    rank = {m: i for i, m in enumerate(PIPELINE)}
    return dict(sorted(groups.items(), key=lambda kv: (rank.get(kv[0], len(rank)), kv[0])))


def api_page() -> str:
    lines = [
        "# Python API",
        "",
        "Every public name of `jaxsusp`, grouped by the module that defines it, with its "
        "docstring. Generated from `jaxsusp._API` and the docstrings themselves.",
        "",
        "```python",
        "import jax",
        'jax.config.update("jax_enable_x64", True)   # jaxsusp computes in float64',
        "import jaxsusp",
        "```",
        "",
    ]
    for module, names in api_groups().items():
        mod = importlib.import_module(f"jaxsusp.{module}")
        para = (mod.__doc__ or module).strip().split("\n\n")[0]
        title = re.split(r"\.\s+(?=[A-Z])", " ".join(para.split()))[0].rstrip(".")  # 1st sentence
        title = re.sub(r":\w+:`~?([^`]*)`", r"\1", title).replace("``", "`")  # rst roles
        lines += [f"## {_md(title)}", "", f"`jaxsusp.{module}`", ""]
        for name in names:
            lines += [
                f"::: jaxsusp.{module}.{name}",
                "    options:",
                f"      heading: jaxsusp.{name}",
                "      show_root_heading: true",
                "      show_root_full_path: false",
                "      heading_level: 3",
                "",
            ]
    lines += [
        "## The design of experiments",
        "",
        "`jaxsusp.doe`: the DOE's Python API (the module behind `python -m jaxsusp.doe`).",
        "",
    ]
    for name in doe_names():
        lines += [
            f"::: jaxsusp._doe.{name}",
            "    options:",
            f"      heading: jaxsusp.doe.{name}",
            "      show_root_heading: true",
            "      heading_level: 3",
            "",
        ]
    return "\n".join(lines)


def doe_names() -> list:
    """The names ``jaxsusp.doe`` takes from ``jaxsusp._doe`` (its Python API)."""
    import jaxsusp._doe
    import jaxsusp.doe

    return [
        n
        for n, v in vars(jaxsusp.doe).items()
        if not n.startswith("_") and getattr(v, "__module__", None) == "jaxsusp._doe"
    ]


# -- templates --------------------------------------------------------------------------------


def template_examples() -> dict:
    """Template name -> (file, model) of a shipped config or Chrono file built with it."""
    import jaxsusp

    files = sorted(glob.glob(str(ROOT / "configs" / "*.toml")))
    files += sorted(glob.glob(str(ROOT / "data" / "chrono" / "generic_suspension_*.json")))
    out: dict = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for f in files:
            try:
                model = jaxsusp.load(f)
            except jaxsusp.ConfigError:
                continue
            out.setdefault(model.meta("template"), (f, model))
    return out


def _kinds(items) -> list:
    """``[(kind, [names])]`` of joints or elements, in first-seen order, left side only."""
    out: dict = {}
    for it in items:
        name = getattr(it, "name", "")
        if name.startswith("R."):
            continue
        out.setdefault(type(it).__name__, []).append(name)
    return list(out.items())


def templates_page() -> str:
    from jaxsusp import TEMPLATES
    from jaxsusp.templates._builder import TOE_LINK, TOE_LINK_DOC

    examples = template_examples()
    lines = [
        "# Templates",
        "",
        "Every template of `jaxsusp.TEMPLATES`: the hardpoints of its left corner (mm, the "
        "right side mirrored unless `[hardpoints_right]` gives it), its bushings "
        "(`[bushings.NAME]`) and what an axle built from it is made of. Generated from the "
        "template specs and from a model built from the file named. How to use them: "
        "[Templates, rear and unsteered axles](../guides/templates.md).",
        "",
    ]
    for name, spec in TEMPLATES.items():
        mod = importlib.import_module(f"jaxsusp.templates.{name}")
        lines += [f"## `{name}`", ""]
        if mod.__doc__:
            lines += [" ".join(mod.__doc__.split()), ""]
        lines += ["| hardpoint | required | meaning |", "| --- | --- | --- |"]
        for p in spec.hardpoints:
            lines.append(f"| `{p}` | yes | {_md(spec.doc.get(p, ''))} |")
        for p in spec.optional_hardpoints:
            lines.append(f"| `{p}` | optional | {_md(spec.doc.get(p, ''))} |")
        if spec.toe == "tierod":
            for p in TOE_LINK:
                lines.append(
                    f"| `{p}` | in place of the tie rod's (unsteered) | {_md(TOE_LINK_DOC[p])} |"
                )
        lines.append("")
        lines.append(
            "Bushings: " + ", ".join(f"`{b}`" for b in spec.bushings) + "."
            if spec.bushings
            else "Bushings: none."
        )
        lines.append("")
        if name in examples:
            f, model = examples[name]
            rel = Path(f).relative_to(ROOT)
            lines += [
                f"Built from `{rel}` ({model.meta('mode')}; left corner, rack and axle elements):",
                "",
                "- bodies: " + ", ".join(f"`{b}`" for b in model.body_names if b[:2] != "R."),
            ]
            for kind, names in _kinds(model.joints):
                lines.append(f"- joints, {kind}: " + ", ".join(f"`{n}`" for n in names))
            for kind, names in _kinds(model.elements):
                lines.append(f"- elements, {kind}: " + ", ".join(f"`{n}`" for n in names))
            lines.append("")
    return "\n".join(lines)


# -- config keys ------------------------------------------------------------------------------


def _table(path: str) -> str:
    """A Section path as its table in the reference: ``[bushings.lca_front]`` ->
    ``[bushings.NAME]``, ``[[loadcase]] 'x' [loads]`` -> ``[loadcase.loads]``, ``[[test]]
    'x' channel #2`` -> ``[[test.channel]]``."""
    if path == "":
        return "(top level)"
    m = re.match(r"^\[\[([a-z_.]+)\]\]( #\d+| '[^']*')?(.*)$", path)
    if m:
        base, rest = m.group(1), m.group(3).strip()
        if not rest:
            return f"[[{base}]]"
        sub = re.match(r"^\[([a-z_]+)\]$", rest)
        if sub:
            return f"[{base}.{sub.group(1)}]"
        sub = re.match(r"^([a-z_]+) #\d+$", rest)
        if sub:
            return f"[[{base}.{sub.group(1)}]]"
        return f"[[{base}]] {rest}"
    m = re.match(r"^\[bushings\.[a-z_]+\]$", path)
    if m:
        return "[bushings.NAME]"
    return path


def config_reads() -> list:
    """Every key check and read of the config parsers while they load :data:`CONFIGS` (the
    model, its load cases, ``[optimize]``, ``[doe]``) and the fit with its K&C data."""
    import jaxsusp
    from jaxsusp._config import ConfigError, read_toml, recording
    from jaxsusp._doe import parse_doe

    with recording() as reads, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for f in CONFIGS:
            jaxsusp.load(f)
            jaxsusp.load_loadcases(f)
            cfg = read_toml(f)
            if cfg.has("optimize"):
                jaxsusp.load_problem(f)
            parse_doe(cfg)
            if cfg.has("fit"):
                try:
                    jaxsusp.load_fit(f, KC_DATA)
                except ConfigError:  # [fit] of a config without rig data here
                    pass
    return reads


def config_schema(reads=None) -> dict:
    """``{file kind: {table: {key: info}}}`` from :func:`config_reads`: every key a table
    allows, whether it is required, and what the parser checks of it (kind, default, range,
    choices). File kinds: ``config`` and ``kc`` (the K&C data mapping of the fit)."""
    reads = config_reads() if reads is None else reads
    out: dict = {"config": {}, "kc": {}}
    visits: dict = {}  # (kind, table) -> number of key checks of it
    for r in reads:
        kind = "kc" if r["file"].endswith("knc.toml") else "config"
        table = out[kind].setdefault(_table(r["path"]), {})
        if r["what"] == "keys":
            visits[(kind, _table(r["path"]))] = visits.get((kind, _table(r["path"])), 0) + 1
            for k in r["allowed"]:
                table.setdefault(k, {})
            for k in r["required"]:
                info = table.setdefault(k, {})
                info["required"] = info.get("required", 0) + 1
            continue
        info = table.setdefault(r["key"], {})
        info.setdefault("kinds", set()).add(r["what"])
        if r.get("default") is not None:
            info.setdefault("defaults", set()).add(r["default"])
        if r.get("n") is not None:
            info.setdefault("n", set()).add(r["n"])
        for field in ("min", "choices"):
            if r.get(field) is not None:
                info.setdefault(field, r[field])
        if r.get("positive") or r.get("nonneg"):
            info.setdefault("range", "> 0" if r.get("positive") else ">= 0")
    for (kind, table), n in visits.items():
        for info in out[kind][table].values():
            # required: by every check of the table (not only in some templates' or cases')
            info["required"] = info.get("required", 0) == n
    for tables in out.values():
        for table in ("[hardpoints]", "[hardpoints_right]", "[bushings]"):
            if table in tables:
                tables[table] = {}  # their keys are the template's names: see Templates
    return out


KIND = {
    "number": "number",
    "string": "string",
    "boolean": "true / false",
    "table": "table",
    "curve": "[[x, y], ...]",
}


def _kind(info: dict) -> str:
    kinds = info.get("kinds", set())
    if kinds == {"vector"}:
        ns = info.get("n", set())
        return {2: "[a, b]", 3: "[x, y, z]"}.get(next(iter(ns)), "list") if len(ns) == 1 else "list"
    if len(kinds) == 1:
        return KIND[next(iter(kinds))]
    return ""


def _fmt(v) -> str:
    if isinstance(v, float) and v.is_integer():
        return f"{v:.0f}" if abs(v) < 1e15 else f"{v:g}"
    if isinstance(v, (tuple, list)):
        return ", ".join(f"`{x}`" for x in v)
    return f"`{v}`" if isinstance(v, str) else f"{v}"


def _key_rows(table: str, keys: dict, docs: dict) -> list:
    rows = [
        "| key | type | unit | default | range / choices | meaning |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for key, info in keys.items():
        unit, meaning = docs[(table, key)]
        defaults = info.get("defaults", set())
        if info.get("required"):
            default = "required"
        elif len(defaults) == 1:
            default = _fmt(next(iter(defaults)))
            if isinstance(next(iter(defaults)), bool):
                default = "`" + str(next(iter(defaults))).lower() + "`"
        elif len(defaults) > 1:
            default = "depends (see meaning)"
        else:
            default = ""
        rng = []
        if "choices" in info:
            rng.append(_fmt(info["choices"]))
        if "min" in info:
            rng.append(f">= {_fmt(info['min'])}")
        if "range" in info:
            rng.append(info["range"])
        rows.append(
            f"| `{key}` | {_md(_kind(info))} | {_md(unit)} | {_md(default)} | "
            f"{_md('; '.join(rng))} | {_md(meaning)} |"
        )
    return rows


def config_page(schema=None) -> str:
    schema = config_schema() if schema is None else schema
    lines = [
        "# Config files",
        "",
        "Every table and key of a jaxsusp config (TOML), as the parsers read them: the list "
        "of keys, what is required, the defaults and the ranges are recorded from the code "
        "while it loads the shipped configs (`jaxsusp._config.recording`), so they cannot "
        "drift from it; units and meanings are those of `docs/_gen/config_keys.py`, which a "
        "test keeps key for key in step with the parsers. An unknown key is an error naming "
        "the file, the table and the closest known key. Units: mm, N, N/mm, N·mm, N·mm/deg, "
        'deg (Adams frame unless `frame = "iso"`); the hardpoints of each template are on '
        "[Templates](templates.md), the output names of targets on [Outputs](outputs.md).",
        "",
    ]
    for kind, title in (("config", None), ("kc", "K&C rig data mapping (`knc.toml`)")):
        if title:
            lines += [
                f"## {title}",
                "",
                "The mapping file of `python -m jaxsusp.fit CONFIG DATA`: which CSV file holds "
                "which test, and which column which output "
                "([Fitting to rig data](../guides/fitting.md)).",
                "",
            ]
        level = "##" if kind == "config" else "###"
        for table, keys in schema[kind].items():
            lines += [f"{level} `{table}`", ""]
            note = config_keys.TABLES.get((kind, table))
            if note:
                lines += [note, ""]
            if keys:
                lines += _key_rows(table, keys, config_keys.KEYS[kind]) + [""]
    return "\n".join(lines)


# -- outputs ----------------------------------------------------------------------------------


def outputs_page() -> str:
    from jaxsusp._outputs import OUTPUTS, STEERED_ONLY

    groups = {
        "side": "Each wheel (`values['left']`, `values['right']`; CSV `left_KEY`, `right_KEY`)",
        "rack": "The rack (`values['rack']`; CSV `KEY`)",
        "axle": "The axle (`values['axle']`; CSV `axle_KEY`)",
    }
    lines = [
        "# Outputs",
        "",
        "Every value jaxsusp reports, from the registry `jaxsusp._outputs.OUTPUTS`: the keys "
        "of `jaxsusp.characteristics` and of a sweep's values, the sweep's CSV columns, the "
        "names optimiser targets, fit channels and sensitivities take. Source: whose "
        "definition the value follows (the paper: SPEC §5; Adams/Car: SPEC §6). *sweep only*: "
        "computed along a sweep (it needs the sweep's neighbouring steps or its design "
        "point). *steered only*: left out on an axle without a rack. The formulas are on "
        "[Characteristic values](../concepts/steering-axes.md) and "
        "[K&C outputs](../concepts/kc-outputs.md).",
        "",
    ]
    for group, title in groups.items():
        lines += [
            f"## {title}",
            "",
            "| key | unit | source | definition | |",
            "| --- | --- | --- | --- | --- |",
        ]
        for o in OUTPUTS:
            if o.group != group:
                continue
            flags = [
                f
                for f, on in (("sweep only", o.sweep_only), ("steered only", o.key in STEERED_ONLY))
                if on
            ]
            lines.append(
                f"| `{o.key}` | {_md(o.unit)} | {_md(o.source)} | {_md(o.doc)} | "
                f"{', '.join(flags)} |"
            )
        lines.append("")
    return "\n".join(lines)


# -- commands ---------------------------------------------------------------------------------


def parsers() -> dict:
    """Command name -> its ``argparse.ArgumentParser`` (``jaxsusp.cli.COMMANDS``)."""
    from jaxsusp.cli import COMMANDS

    return {name: importlib.import_module(f"jaxsusp.cli.{name}")._parser() for name in COMMANDS}


def _option(action: argparse.Action) -> tuple:
    if action.option_strings:
        names = ", ".join(f"`{o}`" for o in action.option_strings)
        if action.nargs != 0:
            meta = action.metavar or action.dest.upper()
            if isinstance(meta, tuple):
                meta = " ".join(meta)
            names += f" `{meta}`" + (" ..." if action.nargs in ("+", "*") else "")
    else:
        names = f"`{action.metavar or action.dest}`" + (
            " ..." if action.nargs in ("+", "*") else ""
        )
    default = action.default
    if default in (None, False, argparse.SUPPRESS) or action.nargs == 0:
        default = ""
    helptext = (action.help or "") % {"default": action.default, "prog": ""} if action.help else ""
    if action.choices is not None:
        helptext += " (" + ", ".join(map(str, action.choices)) + ")"
    return names, _md(str(default)), _md(helptext)


def cli_page() -> str:
    from jaxsusp.cli import COMMANDS

    lines = [
        "# Commands",
        "",
        "Every command and option, read from the commands' own argument parsers. Each runs as "
        "`python -m jaxsusp.COMMAND`, `python -m jaxsusp COMMAND` and, once installed, "
        "`jaxsusp COMMAND` or `jaxsusp-COMMAND`. Exit codes: 0 done, 1 a target not met "
        "(optimise), 2 bad input (one line naming the file and key), 130 interrupted "
        "(Ctrl-C; finished work is kept).",
        "",
    ]
    for name, p in parsers().items():
        lines += [f"## `{name}`", "", _md(COMMANDS[name]) + ".", ""]
        if p.description:
            lines += [_md(p.description), ""]
        lines += ["```text", p.format_usage().strip(), "```", ""]
        lines += ["| argument | default | meaning |", "| --- | --- | --- |"]
        for a in p._actions:
            if isinstance(a, argparse._HelpAction):
                continue
            n, d, h = _option(a)
            lines.append(f"| {n} | {d} | {h} |")
        lines.append("")
        if p.epilog:
            lines += ["```text", p.epilog.strip(), "```", ""]
    return "\n".join(lines)


PAGES = {
    "reference/api.md": api_page,
    "reference/templates.md": templates_page,
    "reference/config.md": config_page,
    "reference/outputs.md": outputs_page,
    "reference/cli.md": cli_page,
}
