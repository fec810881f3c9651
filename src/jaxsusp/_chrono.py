"""Project Chrono::Vehicle suspension and steering JSON files -> jaxsusp config data.

Chrono::Vehicle (BSD-3-Clause, projectchrono.org) describes a suspension subsystem by the
points of its LEFT side in the subsystem frame (ISO 8855: x forward, y left, z up) in SI
units; the right side is the mirror image. :func:`chrono_config` turns such a file (and
optionally a steering file) into the same data dict a jaxsusp TOML config gives, so
``load(json)`` and ``load(toml written by convert)`` build identical models.

Mapping (Chrono -> jaxsusp):

- ``DoubleWishbone`` -> ``double_wishbone``; ``MacPhersonStrut`` -> ``macpherson``;
  ``MultiLink`` -> ``multilink_trailing``; ``SemiTrailingArm`` -> ``semi_trailing_arm``
  (unsteered: no tie rod, no rack). Other templates (``ThreeLinkIRS``, ``SolidAxle``,
  ``LeafspringAxle``, ``RigidPinnedAxle``, ...) are refused. With ``unsteered=True`` (a
  rear suspension) the tie rods are toe links to the body.
- Points: m -> mm, kept in the ISO frame (the config says ``frame = "iso"``); z is shifted so
  that the ground lies at the wheel centre height minus the loaded radius (jaxsusp puts z = 0
  on the ground). ``Spindle`` ``COM`` is the wheel centre.
- Arm to chassis without ``Bushing Data``: Chrono's revolute joint (kinematic mode). With
  ``Bushing Data``: Chrono's one bushing at the midpoint of the two chassis points, local z
  along the pivot axis: jaxsusp's single pivot bushing (``lca_pivot``/``[bushings.lca]``),
  ``Stiffness Linear`` on the three translations, ``Stiffness Rotational`` on the two conical
  rotations and the ``DOF`` rotational stiffness on the rotation about the pivot axis.
- Chrono's universal joints (multilink lateral and trailing links) -> ball joint with the spin
  about (link axis x chassis axis) locked.
- ``Spring``: ``Spring Coefficient`` and ``Free Length`` -> rate and free length;
  ``Spring Curve Data`` (Chrono's ``NonlinearSpringForce``: tension force as a function of
  ``length - free length``) -> the compressive force against compression from the design
  length; ``Preload`` adds to the force; ``Minimum Length``/``Maximum Length`` (Chrono's
  stops) -> bump and rebound stops with Chrono's default stop curve.
- ``RackPinion`` steering: pinion radius -> rack gain 2*pi*r per pinion revolution. The
  tie-rod inner points (``Tierod`` ``Location Chassis``) are on the rack.

Everything else (masses, inertias, damping, shocks, visualisation radii, steering limits) is
dropped and named in one warning, with the defaults that were assumed.
"""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path

from ._config import ConfigError, read_text

DEFAULT_LOADED_RADIUS_MM = 300.0
DEFAULT_PINION_RATIO_MM = 50.0
# Chrono's steering column is rigid (the pinion angle is imposed), so the steering
# compliance jaxsusp puts between rack and steering wheel is made stiff.
STEERING_COLUMN_RATE = 1.0e6  # N*mm/deg, hardy disc and torsion bar each
# Chrono's default bump/rebound stop curve (SpringForce::enable_stops, "from ADAMS/Car
# example"): penetration m -> force N, interpolated linearly by Chrono. Its last point
# (125 kN at 60 mm, a hard end ten times steeper than the segment before) is left out: the
# C2 spline jaxsusp puts through the table would swing through it and dip to 2 kN at 45 mm
# (a negative rate); without it the spline rises monotonically and continues beyond 50 mm
# with its end slope (about 550 N/mm).
CHRONO_STOP_CURVE = (
    (0.0, 0.0),
    (2.0e-3, 200.0),
    (4.0e-3, 400.0),
    (6.0e-3, 600.0),
    (8.0e-3, 800.0),
    (10.0e-3, 1000.0),
    (20.0e-3, 2500.0),
    (30.0e-3, 4500.0),
    (40.0e-3, 7500.0),
    (50.0e-3, 12500.0),
)
# Chrono's SI -> config units (the inverses of jaxsusp._units' factors).
N_PER_M = 1e-3  # N/m -> N/mm
NM_PER_RAD = 1e3 * math.pi / 180.0  # N*m/rad -> N*mm/deg

TEMPLATES = {
    "DoubleWishbone": "double_wishbone",
    "MacPhersonStrut": "macpherson",
    "MultiLink": "multilink_trailing",
    "SemiTrailingArm": "semi_trailing_arm",
}
UNSTEERED = ("SemiTrailingArm",)  # no tie rod: never on a rack
REFUSED: dict = {}


class ChronoWarning(UserWarning):
    """What a Chrono file holds that the converted jaxsusp config leaves out or assumes."""


def strip_json(text: str) -> str:
    """Strict JSON from Chrono's JSON dialect.

    Chrono reads its files with RapidJSON's comment and trailing-comma extensions, and some
    shipped files use them: ``//`` and ``/* */`` comments (outside strings) are removed and
    a comma before a closing ``}`` or ``]`` is dropped.
    """
    out = []
    i, n = 0, len(text)
    in_str = False
    while i < n:
        c = text[i]
        if in_str:
            out.append(c)
            if c == "\\" and i + 1 < n:
                out.append(text[i + 1])
                i += 1
            elif c == '"':
                in_str = False
            i += 1
        elif c == '"':
            in_str = True
            out.append(c)
            i += 1
        elif text.startswith("//", i):
            j = text.find("\n", i)
            i = n if j < 0 else j
        elif text.startswith("/*", i):
            j = text.find("*/", i + 2)
            i = n if j < 0 else j + 2
        elif c in "}]":
            k = len(out) - 1
            while k >= 0 and out[k] in " \t\r\n":
                k -= 1
            if k >= 0 and out[k] == ",":
                del out[k]
            out.append(c)
            i += 1
        else:
            out.append(c)
            i += 1
    return "".join(out)


def read_json(path) -> dict:
    """A Chrono JSON file as a dict (comments and trailing commas tolerated)."""
    path = Path(path)
    file = str(path)
    text = read_text(path, "JSON")  # a ConfigError for a missing, binary, non-UTF-8 ... file
    try:
        data = json.loads(strip_json(text))
    except json.JSONDecodeError as exc:
        raise ConfigError(f"{file}: not valid JSON: {exc}") from None
    except RecursionError:
        raise ConfigError(f"{file}: not valid JSON: nested too deeply") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{file}: expected a JSON object at the top level")
    return data


class _Reader:
    """Reads a Chrono JSON dict, recording which keys were used (the rest is dropped)."""

    def __init__(self, data: dict, file: str):
        self.data = data
        self.file = file
        self.used: set = set()

    def error(self, path: tuple, msg: str) -> ConfigError:
        where = " / ".join(f'"{p}"' for p in path)
        return ConfigError(f"{self.file}: {where}: {msg}")

    def has(self, *path) -> bool:
        d = self.data
        for p in path:
            if not isinstance(d, dict) or p not in d:
                return False
            d = d[p]
        return True

    def use(self, *path):
        """Mark a key as read (it carries no model data, but it is not dropped either)."""
        if self.has(*path):
            self.used.add(path)

    def get(self, *path):
        d = self.data
        for n, p in enumerate(path):
            if not isinstance(d, dict):
                raise self.error(path[:n], "expected a JSON object")
            if p not in d:
                raise self.error(path, "missing (required)")
            d = d[p]
        self.used.add(path)
        return d

    def number(self, *path, min=None) -> float:
        v = self.get(*path)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise self.error(path, f"expected a finite number, got {v!r}")
        if min is not None and v < min:
            raise self.error(path, f"expected a number >= {min:g}, got {v:g}")
        return float(v)

    def vector(self, *path) -> list:
        v = self.get(*path)
        if not isinstance(v, list) or len(v) != 3:
            raise self.error(path, f"expected a list of 3 numbers, got {v!r}")
        if any(isinstance(x, bool) or not isinstance(x, (int, float)) for x in v):
            raise self.error(path, f"expected a list of 3 numbers, got {v!r}")
        return [float(x) for x in v]

    def curve(self, *path) -> list:
        v = self.get(*path)
        ok = isinstance(v, list) and len(v) >= 2
        ok = ok and all(
            isinstance(r, list)
            and len(r) == 2
            and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in r)
            for r in v
        )
        if not ok:
            raise self.error(path, "expected a table [[x, y], ...] of at least 2 rows")
        xs = [float(r[0]) for r in v]
        if any(b <= a for a, b in zip(xs, xs[1:])):
            raise self.error(path, "x values must be strictly increasing")
        return [(float(r[0]), float(r[1])) for r in v]

    def dropped(self) -> list:
        """Keys never read: a whole object by its own name, else its unread members."""
        out = []

        def walk(d, path):
            for k, v in d.items():
                p = path + (k,)
                if p in self.used:
                    continue
                if isinstance(v, dict) and any(u[: len(p)] == p for u in self.used):
                    walk(v, p)
                else:
                    out.append(".".join(p))  # key names hold no dots in Chrono files

        walk(self.data, ())
        groups: dict = {}
        for p in out:
            parent, _, leaf = p.rpartition(".")
            groups.setdefault(parent, []).append(leaf)
        return [(f"{g} ({', '.join(v)})" if g else ", ".join(v)) for g, v in groups.items()]


def _kind(r: _Reader) -> tuple:
    typ = r.get("Type") if r.has("Type") else None
    template = r.get("Template") if r.has("Template") else None
    return typ, template


def chrono_config(
    path, *, steering=None, loaded_radius: float | None = None, unsteered: bool = False
) -> tuple[dict, str]:
    """The jaxsusp config data of a Chrono suspension file.

    **Arguments:**

    - `path`: a Chrono::Vehicle suspension JSON file (``"Type": "Suspension"``).
    - `steering`: optional Chrono steering JSON file (``"Template": "RackPinion"``).
    - `loaded_radius`: wheel centre to ground at design (mm); Chrono's suspension files have
      no tyre, so the default is ``DEFAULT_LOADED_RADIUS_MM``.
    - `unsteered`: the suspension is a rear (unsteered) one: its ``Tierod`` ``Location
      Chassis`` is on the body, as Chrono joins it when no steering subsystem drives it, and
      the tie rods become toe links (``toe_link_inner`` / ``toe_link_outer``, rigid: a
      universal joint at the body end, as Chrono's tie-rod body has). A ``SemiTrailingArm``
      has no tie rod and is always unsteered.

    **Returns:** ``(data, note)``: the config as a dict (what ``tomllib`` gives for the
    equivalent TOML) and one line naming what was dropped and which defaults were assumed.

    **Raises:** :class:`ConfigError` naming the file and what is unsupported.
    """
    file = str(path)
    r = _Reader(read_json(path), file)
    typ, template = _kind(r)
    if typ != "Suspension":
        hint = " (pass it as steering=)" if typ == "Steering" else ""
        raise ConfigError(
            f'{file}: not a suspension file ("Type": {typ!r}, "Template": {template!r}); '
            f"jaxsusp reads Chrono suspension subsystem files{hint}"
        )
    if template in REFUSED:
        raise ConfigError(
            f"{file}: Chrono template {template!r} is not supported: {REFUSED[template]}"
        )
    if template not in TEMPLATES:
        raise ConfigError(
            f"{file}: Chrono template {template!r} is not supported (jaxsusp reads "
            f"{', '.join(TEMPLATES)})"
        )
    r.use("Name")
    assumed = []
    R = DEFAULT_LOADED_RADIUS_MM if loaded_radius is None else float(loaded_radius)
    if not (math.isfinite(R) and R > 0):
        raise ConfigError(f"{file}: loaded_radius: expected a positive number (mm), got {R!r}")
    if loaded_radius is None:
        assumed.append(f"loaded radius {R:g} mm (not in Chrono suspension files)")

    wc = r.vector("Spindle", "COM")
    dz = R * 1e-3 - wc[2]

    def pt(*p):
        x, y, z = r.vector(*p)
        return [_mm(x), _mm(y), _mm(z + dz)]

    no_rack = unsteered or template in UNSTEERED
    if no_rack and steering is not None:
        raise ConfigError(
            f"{file}: steering= was given for an unsteered suspension"
            + (f" (Chrono template {template!r} has no tie rod)" if template in UNSTEERED else "")
        )
    hp, bushings, mode = _TEMPLATE_READERS[template](r, pt)
    if no_rack and "tierod_inner" in hp:
        hp["toe_link_inner"] = hp.pop("tierod_inner")
        hp["toe_link_outer"] = hp.pop("tierod_outer")
        if bushings:  # a rigid link in a config with bushings (kinematic mode needs none)
            bushings["toe_link"] = {"rigid": True}
    hp["wheel_center"] = pt("Spindle", "COM")
    data = {
        "template": TEMPLATES[template],
        "frame": "iso",
        "mode": mode,
        "name": str(r.data.get("Name", Path(file).stem)),
        "description": f"converted from Project Chrono::Vehicle file {Path(file).name}",
        "wheel": {
            "loaded_radius": R,
            "toe": r.number("Toe Angle (deg)") if r.has("Toe Angle (deg)") else 0.0,
            "camber": r.number("Camber Angle (deg)") if r.has("Camber Angle (deg)") else 0.0,
        },
        "hardpoints": hp,
    }
    if bushings:
        data["bushings"] = bushings
    lo, up = hp["spring_lower"], hp["spring_upper"]
    data.update(_spring(r, math.dist(lo, up) * 1e-3))
    if no_rack:
        steer_dropped = []
        assumed.append("unsteered: no rack" + (", the tie rods as toe links" if unsteered else ""))
    else:
        steer, steer_dropped, steer_assumed = _steering(steering)
        data["steering"] = steer
        assumed += steer_assumed
    dropped = r.dropped() + steer_dropped
    note = (
        f"{file}: read as jaxsusp template {TEMPLATES[template]!r}"
        + (f" with {Path(steering).name}" if steering is not None else "")
        + "; dropped (not used by a quasi-static K&C model): "
        + (", ".join(dropped) if dropped else "nothing")
        + "; assumed: "
        + "; ".join(assumed)
    )
    return data, note


def _mm(v: float) -> float:
    return round(v * 1e3, 9)


def _bushing(r: _Reader, arm: str) -> dict:
    b = ("Bushing Data",)
    k = r.number(arm, *b, "Stiffness Linear", min=0.0) * N_PER_M
    kr = r.number(arm, *b, "Stiffness Rotational", min=0.0) * NM_PER_RAD
    kdof = 0.0
    if r.has(arm, *b, "DOF", "Stiffness Rotational"):
        kdof = r.number(arm, *b, "DOF", "Stiffness Rotational", min=0.0) * NM_PER_RAD
    if k <= 0:
        raise r.error((arm, *b, "Stiffness Linear"), "must be positive")
    return {"stiffness": [k, k, k], "torsional": [kr, kr, kdof]}


def _no_bushing(r: _Reader, *arms):
    for arm in arms:
        if r.has(arm, "Bushing Data"):
            raise r.error(
                (arm, "Bushing Data"),
                "bushings are read for the control arms of a DoubleWishbone only",
            )


def _double_wishbone(r: _Reader, pt) -> tuple:
    hp = {}
    bushings = {}
    for arm, name in (("Upper Control Arm", "uca"), ("Lower Control Arm", "lca")):
        hp[f"{name}_front"] = pt(arm, "Location Chassis Front")
        hp[f"{name}_rear"] = pt(arm, "Location Chassis Back")
        hp[f"{name}_outer"] = pt(arm, "Location Upright")
        if r.has(arm, "Bushing Data"):
            hp[f"{name}_pivot"] = [
                0.5 * (a + b) for a, b in zip(hp[f"{name}_front"], hp[f"{name}_rear"])
            ]
            bushings[name] = _bushing(r, arm)
    # An arm without bushing data is on Chrono's revolute joint; in a config with bushings
    # its two pivots are rigid (together a revolute joint).
    if bushings:
        for name in ("uca", "lca"):
            if name not in bushings:
                bushings[f"{name}_front"] = {"rigid": True}
                bushings[f"{name}_rear"] = {"rigid": True}
    _tierod(pt, hp)
    hp["spring_upper"] = pt("Spring", "Location Chassis")
    hp["spring_lower"] = pt("Spring", "Location Arm")
    return hp, bushings, "elastokinematic" if bushings else "kinematic"


def _macpherson(r: _Reader, pt) -> tuple:
    _no_bushing(r, "Control Arm")
    hp = {
        "lca_front": pt("Control Arm", "Location Chassis Front"),
        "lca_rear": pt("Control Arm", "Location Chassis Back"),
        "lca_outer": pt("Control Arm", "Location Upright"),
        # Chrono's strut slides in the upright along the spring line (cylindrical joint at
        # the spring's upright point) and is held at the chassis spring point.
        "spring_upper": pt("Spring", "Location Chassis"),
        "spring_lower": pt("Spring", "Location Upright"),
    }
    hp["strut_upper"] = list(hp["spring_upper"])
    hp["strut_lower"] = list(hp["spring_lower"])
    _tierod(pt, hp)
    return hp, {}, "kinematic"


def _multilink(r: _Reader, pt) -> tuple:
    _no_bushing(r, "Upper Arm", "Lateral", "Trailing Link")
    hp = {
        "uca_front": pt("Upper Arm", "Location Chassis Front"),
        "uca_rear": pt("Upper Arm", "Location Chassis Back"),
        "uca_outer": pt("Upper Arm", "Location Upright"),
    }
    bushings = {}
    for link, name in (("Lateral", "lateral"), ("Trailing Link", "trailing")):
        hp[f"{name}_inner"] = pt(link, "Location Chassis")
        hp[f"{name}_outer"] = pt(link, "Location Upright")
        a = r.vector(link, "Universal Joint Axis Link")
        c = r.vector(link, "Universal Joint Axis Chassis")
        spin = [a[1] * c[2] - a[2] * c[1], a[2] * c[0] - a[0] * c[2], a[0] * c[1] - a[1] * c[0]]
        norm = math.sqrt(sum(x * x for x in spin))
        if norm < 1e-6:
            raise r.error((link, "Universal Joint Axis Link"), "parallel to the chassis axis")
        bushings[name] = {"rigid": True, "spin_axis": [round(x / norm, 12) for x in spin]}
    _tierod(pt, hp)
    hp["spring_upper"] = pt("Spring", "Location Chassis")
    hp["spring_lower"] = pt("Spring", "Location Link")
    return hp, bushings, "kinematic"


def _semi_trailing_arm(r: _Reader, pt) -> tuple:
    _no_bushing(r, "Trailing Arm")
    hp = {
        "arm_inner": pt("Trailing Arm", "Location Chassis Inner"),
        "arm_outer": pt("Trailing Arm", "Location Chassis Outer"),
        "spring_upper": pt("Spring", "Location Chassis"),
        "spring_lower": pt("Spring", "Location Arm"),
    }
    # The arm's revolute joint on the spindle is the wheel's spin bearing (the wheel centre
    # is Spindle COM); Chrono's arm pivots on a revolute joint through its two chassis points.
    r.use("Trailing Arm", "Location Spindle")
    return hp, {}, "kinematic"


def _tierod(pt, hp: dict):
    hp["tierod_inner"] = pt("Tierod", "Location Chassis")
    hp["tierod_outer"] = pt("Tierod", "Location Upright")


_TEMPLATE_READERS = {
    "DoubleWishbone": _double_wishbone,
    "MacPhersonStrut": _macpherson,
    "MultiLink": _multilink,
    "SemiTrailingArm": _semi_trailing_arm,
}


def _spring(r: _Reader, L: float) -> dict:
    """``[spring]`` and the stops from Chrono's ``Spring`` (L: design length, m)."""
    s = ("Spring",)
    free = r.number(*s, "Free Length", min=0.0)
    P = r.number(*s, "Preload") if r.has(*s, "Preload") else 0.0
    out: dict[str, dict] = {}
    if r.has(*s, "Spring Coefficient"):
        if r.has(*s, "Spring Curve Data"):
            raise r.error(s, "give either Spring Coefficient or Spring Curve Data")
        k = r.number(*s, "Spring Coefficient", min=0.0)
        if k <= 0:
            raise r.error((*s, "Spring Coefficient"), "must be positive")
        if P == 0.0:
            out["spring"] = {"rate": k * N_PER_M, "free_length": _mm(free)}
        else:
            out["spring"] = {"rate": k * N_PER_M, "preload": P + k * (free - L)}
    elif r.has(*s, "Spring Curve Data"):
        # Chrono: tension = map(length - free length), so the compressive force at a
        # compression c from the design length is P - map(L - c - free).
        pts = r.curve(*s, "Spring Curve Data")
        rows = [[_mm(-(x + free - L)), P - y] for x, y in reversed(pts)]
        out["spring"] = {"curve": rows}
    else:
        raise r.error(s, "needs Spring Coefficient or Spring Curve Data")
    has_min, has_max = r.has(*s, "Minimum Length"), r.has(*s, "Maximum Length")
    if has_min and has_max:
        lmin = r.number(*s, "Minimum Length", min=0.0)
        lmax = r.number(*s, "Maximum Length", min=0.0)
        curve = [[_mm(x), y] for x, y in CHRONO_STOP_CURVE]
        if not lmin < L < lmax:
            raise r.error(
                s,
                f"design length {L:.4g} m is outside [Minimum Length, Maximum Length] = "
                f"[{lmin:g}, {lmax:g}] m: the stops would be engaged at design",
            )
        out["bump_stop"] = {"clearance": _mm(L - lmin), "curve": curve}
        out["rebound_stop"] = {"clearance": _mm(lmax - L), "curve": curve}
    return out


def _steering(path) -> tuple:
    """``[steering]`` from a Chrono steering file (or the defaults), dropped keys, assumed."""
    column = {
        "hardy_disc_rate": STEERING_COLUMN_RATE,
        "torsion_bar_rate": STEERING_COLUMN_RATE,
    }
    stiff = (
        f"steering column stiff ({STEERING_COLUMN_RATE:g} N*mm/deg hardy disc and torsion "
        "bar; Chrono imposes the pinion angle), no power assist"
    )
    if path is None:
        return (
            {"pinion_ratio": DEFAULT_PINION_RATIO_MM, **column},
            [],
            [
                f"no steering file: tie-rod inner points on a rack of "
                f"{DEFAULT_PINION_RATIO_MM:g} mm per pinion revolution",
                stiff,
            ],
        )
    file = str(path)
    r = _Reader(read_json(path), file)
    typ, template = _kind(r)
    if typ != "Steering":
        raise ConfigError(
            f'{file}: not a steering file ("Type": {typ!r}); steering= takes a Chrono '
            "steering subsystem file"
        )
    if template == "PitmanArm":
        raise ConfigError(
            f"{file}: Chrono template 'PitmanArm' is not supported: a Pitman-arm linkage "
            "(Pitman arm, drag link, idler arm) cannot be mapped onto jaxsusp's steering rack; "
            "convert without steering= to hold the tie rods on a default rack"
        )
    if template != "RackPinion":
        raise ConfigError(
            f"{file}: Chrono steering template {template!r} is not supported "
            "(jaxsusp reads RackPinion)"
        )
    r.use("Name")
    radius = r.number("Pinion", "Radius", min=0.0)
    if radius <= 0:
        raise r.error(("Pinion", "Radius"), "must be positive")
    ratio = _mm(2.0 * math.pi * radius)
    dropped = [f"{Path(file).name}:{k}" for k in r.dropped()]
    return {"pinion_ratio": ratio, **column}, dropped, [stiff]


def warn_note(note: str):
    """Issue the one conversion warning."""
    warnings.warn(note, ChronoWarning, stacklevel=3)
