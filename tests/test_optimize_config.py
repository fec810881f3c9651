"""``[optimize]`` parsing, the TOML writer, and design variables written back as configs.

No sweeps here: a design written as TOML and loaded again must give exactly the model the
optimiser evaluates (points, derived lengths and preloads, rates, curves), for every template
and for an ISO-frame config, with tied, split and log-scaled variables.
"""

import tomllib
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxsusp
from conftest import CONFIGS
from jaxsusp._config import read_toml
from jaxsusp._design import Design, parse_variables
from jaxsusp._objective import load_problem
from jaxsusp._toml import dumps
from jaxsusp.templates import load_config


@pytest.mark.parametrize("name", ["double_wishbone", "macpherson", "multilink_front"])
def test_toml_writer_round_trips_every_config(name):
    data = tomllib.loads((CONFIGS / f"{name}.toml").read_text())
    assert tomllib.loads(dumps(data, header="a\nb")) == data


def test_toml_writer_nested_tables_and_arrays_of_tables():
    data = {
        "a": 1,
        "t": {"x": [1.5, -2.0], "sub": {"s": 'q"uote'}},
        "loadcase": [{"name": "a", "loads": {"rack_force": 10.0}}, {"name": "b"}],
        "optimize": {"method": "adam", "variable": [{"rate": "spring.rate"}]},
        "odd key": True,
    }
    assert tomllib.loads(dumps(data)) == data


VARIABLES = {
    "double_wishbone": """
[[optimize.variable]]
hardpoint = "lca_outer"
range = [-5.0, 5.0]
[[optimize.variable]]
hardpoint = "tierod_inner"
axis = ["y", "z"]
range = [-5.0, 5.0]
[[optimize.variable]]
hardpoint = "uca_outer"
axis = "x"
range = [-5.0, 5.0]
split = true
[[optimize.variable]]
hardpoint = "spring_upper"
axis = "z"
range = [-5.0, 5.0]
[[optimize.variable]]
rate = "bushings.lca_front.torsional.z"
range = [0.5, 2.0]
[[optimize.variable]]
rate = "spring.rate"
range = [0.5, 2.0]
[[optimize.variable]]
rate = "arb.rate"
range = [0.5, 2.0]
[[optimize.variable]]
rate = "steering.torsion_bar_rate"
range = [0.5, 2.0]
[[optimize.variable]]
rate = "rebound_stop.rate"
range = [0.5, 2.0]
[[optimize.variable]]
curve = "bump_stop.curve"
range = [0.5, 2.0]
[[optimize.variable]]
curve = "steering.boost"
range = [0.5, 2.0]
""",
    "multilink_front": """
[[optimize.variable]]
hardpoint = "lower_outer"
axis = ["x", "y"]
range = [-5.0, 5.0]
[[optimize.variable]]
hardpoint = "spring_lower"
range = [-5.0, 5.0]
[[optimize.variable]]
rate = "bushings.strut.stiffness.x"
bounds = [1000.0, 3000.0]
[[optimize.variable]]
curve = "bushings.strut.curve_z"
range = [0.5, 2.0]
""",
}


def base_text(name: str) -> str:
    """A shipped config without its [optimize] section (the tests add their own)."""
    return (CONFIGS / f"{name}.toml").read_text().split("\n[optimize]")[0] + "\n"


def _leaves(m):
    return [np.asarray(x) for x in jax.tree_util.tree_leaves(eqx.filter(m, eqx.is_array))]


def _iso(text: str) -> str:
    """The same axle in ISO coordinates (x forward, y left): every hardpoint's x, y negated."""
    data = tomllib.loads(text)
    data["frame"] = "iso"
    data["hardpoints"] = {k: [-v[0], -v[1], v[2]] for k, v in data["hardpoints"].items()}
    return dumps(data)


@pytest.mark.parametrize(
    "name,iso", [("double_wishbone", False), ("double_wishbone", True), ("multilink_front", False)]
)
def test_written_design_loads_to_the_applied_model(name, iso, tmp_path):
    text = base_text(name) + "\n[optimize]\n" + VARIABLES[name]
    if iso:
        text = _iso(text)
    src = tmp_path / "in.toml"
    src.write_text(text)
    cfg = read_toml(src)
    model = load_config(cfg)
    design = Design(cfg, model, parse_variables(cfg.table("optimize"), cfg, model))
    # At the initial values the applied model is the loaded one.
    for a, b in zip(_leaves(design.apply(jnp.asarray(design.x0))), _leaves(model)):
        np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-15)
    rng = np.random.default_rng(0)
    z = rng.uniform(0.0, 1.0, len(design.variables))
    x = design.from_z(jnp.asarray(z))
    applied = design.apply(jnp.asarray(design.rounded(x)))
    out = tmp_path / "out.toml"
    design.write(x, out, header="test")
    reloaded = jaxsusp.load(out)
    la, lb = _leaves(applied), _leaves(reloaded)
    assert len(la) == len(lb)
    for a, b in zip(la, lb):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-15)
    # The variables did move the model, and the input file is untouched.
    assert any(not np.allclose(a, b) for a, b in zip(la, _leaves(model)))
    assert src.read_text() == text
    with pytest.raises(jaxsusp.ConfigError, match="refusing to overwrite"):
        design.write(x, src)
    # Round trip of the variables themselves.
    np.testing.assert_allclose(np.asarray(design.to_z(x)), z, atol=1e-12)
    np.testing.assert_allclose(design.rounded(x), np.asarray(x), rtol=1e-6, atol=1e-4)


BASE = """
[optimize]
[[optimize.loadcase]]
name = "t"
type = "parallel_travel"
values = [-10.0, 10.0]
[[optimize.variable]]
hardpoint = "lca_outer"
axis = "x"
range = [-5.0, 5.0]
[[optimize.target]]
value = "r_k_mm"
loadcase = "t"
window = [0.0, 10.0]
"""

BAD = [
    (
        BASE.replace('hardpoint = "lca_outer"', 'hardpoint = "lca_outr"'),
        r"\[\[optimize.variable\]\] #1 hardpoint: unknown hardpoint 'lca_outr' "
        r"\(did you mean 'lca_outer'\?\)",
    ),
    (BASE.replace("range = [-5.0, 5.0]", "range = [5.0, 5.0]"), "range: empty bound"),
    (BASE.replace("range = [-5.0, 5.0]", "range = [5.0, -5.0]"), "lower bound 5 is above upper"),
    (
        BASE.replace("range = [-5.0, 5.0]", "bounds = [10.0, 20.0]"),
        "initial value 0 lies outside the bounds",
    ),
    (BASE.replace("window = [0.0, 10.0]", "window = [10.0, 0.0]"), "window: lower 10 is above"),
    (BASE.replace("window = [0.0, 10.0]", "window = [3.0, 3.0]"), "window: empty window"),
    (BASE.replace('value = "r_k_mm"', 'value = "r_kk_mm"'), "unknown value 'r_kk_mm'"),
    (BASE.replace('loadcase = "t"', 'loadcase = "x"'), "no load case 'x'"),
    (BASE.replace('axis = "x"', 'axis = "w"'), "axis: expected 'x', 'y', 'z'"),
    (BASE.replace("[optimize]\n", '[optimize]\nmethod = "bfgs"\n'), "method: expected one of"),
    (BASE.replace("[optimize]\n", "[optimize]\niteratons = 5\n"), "did you mean 'iterations'"),
    (
        BASE.replace('hardpoint = "lca_outer"\naxis = "x"\nrange', 'rate = "spring.rat"\nrange'),
        "unknown rate 'spring.rat'",
    ),
    (
        BASE.replace(
            'hardpoint = "lca_outer"\naxis = "x"\nrange = [-5.0, 5.0]',
            'rate = "bushings.lca_front.stiffness.x"\nrange = [-1.0, 2.0]',
        ),
        "a rate's range is a pair of factors > 0",
    ),
    (
        BASE.replace('hardpoint = "lca_outer"', 'hardpoint = "lca_outer"\nrate = "spring.rate"'),
        "give exactly one of 'hardpoint', 'rate' or 'curve'",
    ),
    (BASE.replace("[[optimize.target]]\n", "").split('value = "r_k_mm"')[0], "target: missing"),
    (
        BASE + '[[optimize.box]]\nhardpoint = "lca_outer"\nmin = [-1.0, -800, 100]\n'
        "max = [1.0, -700.0, 100.0]\n",
        "empty box",
    ),
    (
        BASE + '[[optimize.link]]\npoints = ["lca_outer", "nope"]\nmax_change = 1.0\n',
        "unknown hardpoint 'nope'",
    ),
    (
        BASE + '[[optimize.bushing]]\nname = "strut"\nmax_deflection = 1.0\n',
        "no elastic bushing 'strut'",
    ),
]


@pytest.mark.parametrize("text,match", BAD)
def test_bad_optimize_entries_give_a_clear_message(text, match, tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text((CONFIGS / "double_wishbone.toml").read_text() + text)
    with pytest.raises(jaxsusp.ConfigError, match=match) as e:
        load_problem(path)
    assert str(path) in str(e.value)


def test_rate_behind_a_curve_is_refused(tmp_path):
    text = base_text("multilink_front") + BASE.replace(
        'hardpoint = "lca_outer"\naxis = "x"', 'rate = "bushings.strut.stiffness.z"'
    ).replace("range = [-5.0, 5.0]", "range = [0.5, 2.0]")
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(jaxsusp.ConfigError, match="curve_z, which replaces this rate"):
        load_problem(path)


def test_packaging_box_tightens_bounds(tmp_path):
    path = tmp_path / "box.toml"
    path.write_text(
        (CONFIGS / "double_wishbone.toml").read_text()
        + BASE
        + '[[optimize.box]]\nhardpoint = "lca_outer"\nmin = [-2.0, -800.0, 100.0]\n'
        "max = [3.0, -700.0, 200.0]\n"
    )
    _, _, design, _, _ = load_problem(path)
    v = design.variables[0]
    assert (v.lo, v.hi) == (-2.0, 3.0)


def test_shipped_default_config_has_an_optimize_section():
    cfg, model, design, problem, settings = load_problem(CONFIGS / "multilink_front.toml")
    kinds = {v.kind for v in design.variables}
    assert {"hardpoint", "rate"} <= kinds
    assert len(problem.targets) >= 5
    assert {t.case for t in problem.targets} >= {"opt_travel", "opt_braking"}
    assert read_toml(CONFIGS / "multilink_front.toml").data["template"] == "multilink_5"


def test_default_output_folders_never_overwrite(tmp_path, monkeypatch, capsys):
    """Without --out, a rerun writes to optimize/<name>-2, -3, ... and --resume continues the
    last one that holds results (the README's first command can be run again)."""
    from jaxsusp.cli.optimize import _default_out

    monkeypatch.chdir(tmp_path)
    base = Path("optimize") / "axle"
    assert _default_out("configs/axle.toml", False) == base
    assert _default_out("configs/axle.toml", True) == base
    base.mkdir(parents=True)
    assert _default_out("configs/axle.toml", False) == base  # empty: not a run yet
    (base / "summary.md").write_text("x")
    assert _default_out("configs/axle.toml", False) == Path("optimize/axle-2")
    assert "optimize/axle holds an earlier run" in capsys.readouterr().out
    Path("optimize/axle-2").mkdir()
    (Path("optimize/axle-2") / "history.csv").write_text("x")
    assert _default_out("configs/axle.toml", False) == Path("optimize/axle-3")
    assert _default_out("configs/axle.toml", True) == Path("optimize/axle-2")


@pytest.mark.parametrize("name", ["double_wishbone", "macpherson", "multilink_front"])
def test_every_registered_rate_loads_as_the_registry_applies_it(name, tmp_path):
    """Every rate of the parameter registry a config has (every scalar rate, the tyre rate
    added where the config has none, every bushing rate and curve) as a design variable:
    written to a config and loaded, the design gives exactly the model the registry's apply
    gives, so the builder reads what the registry moves (one entry per rate)."""
    from jaxsusp._parameters import RATES, bushing_entries

    data = tomllib.loads(base_text(name))
    data["wheel"].setdefault("tyre_vertical_rate", 250.0)
    paths = [r.path for r in RATES if r.value(data) is not None]
    assert "wheel.tyre_vertical_rate" in paths and "spring.rate" in paths
    entries = [e for n, b in data.get("bushings", {}).items() for e in bushing_entries(n, b)]
    assert entries, "every shipped config has elastic bushings"
    text = dumps(data) + "\n[optimize]\n"
    for kind, path in [("rate", p) for p in paths] + entries:
        text += f'[[optimize.variable]]\n{kind} = "{path}"\nrange = [0.6, 1.7]\n'
    src = tmp_path / "in.toml"
    src.write_text(text)
    cfg = read_toml(src)
    model = load_config(cfg)
    design = Design(cfg, model, parse_variables(cfg.table("optimize"), cfg, model))
    assert len(design.variables) == len(paths) + len(entries)
    z = np.random.default_rng(1).uniform(0.0, 1.0, len(design.variables))
    x = design.rounded(design.from_z(jnp.asarray(z)))
    applied = design.apply(jnp.asarray(x))
    design.write(x, tmp_path / "out.toml", header="test")
    la, lb = _leaves(applied), _leaves(jaxsusp.load(tmp_path / "out.toml"))
    assert len(la) == len(lb)
    for a, b in zip(la, lb):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-15)
    moved = sum(not np.array_equal(a, b) for a, b in zip(la, _leaves(model)))
    assert moved >= len(paths), moved
