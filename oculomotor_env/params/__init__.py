"""Typed, validated plant parameters loaded from a TOML data file.

Every leaf of the file is a quantity ``{value, unit, status, source}``. The schema below fixes,
for every key, the unit the file must use, the allowed range and the factor to SI; anything
else (an unknown key, a missing strand, a wrong unit, a non-finite or out-of-range number)
raises :class:`ParameterError` naming the parameter and the allowed range.
"""

from __future__ import annotations

import copy
import math
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from oculomotor_env.units import GF
from oculomotor_env.params.geometry import validate_geometry

__all__ = [
    "ParameterError",
    "Quantity",
    "PlantParams",
    "load_params",
    "default_params_path",
    "MUSCLES",
    "LAYERED_MUSCLES",
    "PULLEY_MUSCLES",
    "VARIANTS",
    "VARIANT_COMPARTMENTS",
    "COMPARTMENTS",
    "COMPARTMENT_MUSCLES",
    "DEFAULT_VARIANT",
]

MUSCLES = ("LR", "MR", "SR", "IR", "SO", "IO")
LAYERED_MUSCLES = ("LR", "MR")
"""The recti that are bilaminar with a moving pulley tube in the default plant."""
PULLEY_MUSCLES = ("LR", "MR", "SR", "IR")
"""The recti that may have a pulley-tube table ``[pulleys.<M>]``: LR and MR always, SR and IR for
the ``four_recti`` variant."""
VARIANTS = {"horizontal": LAYERED_MUSCLES, "four_recti": PULLEY_MUSCLES, "lr_compartments": LAYERED_MUSCLES}
"""Plant variants: the recti built bilaminar (OL on a moving pulley tube, GL through it). The
others (and SO, IO) pass fixed pulleys."""
COMPARTMENT_MUSCLES = ("LR", "MR")
"""The recti whose intramuscular nerve divides into a superior and an inferior compartment (da Silva
Costa et al. 2011): the ones that may have a ``[compartments.<M>]`` table."""
COMPARTMENTS = ("superior", "inferior")
"""A compartmented rectus's transverse halves, in strand order (strand suffix S, I)."""
VARIANT_COMPARTMENTS = {"horizontal": (), "four_recti": (), "lr_compartments": ("LR",)}
"""The recti of each variant that are split transversely into superior and inferior compartments,
each with its own GL and OL strand (and innervation): ``lr_compartments``, the LR."""
DEFAULT_VARIANT = "horizontal"
STATUSES = ("read", "read-secondary", "derived", "estimate", "fitted", "model-output")

# unit label -> factor to SI
_SI = {
    "ms": 1e-3,
    "mm": 1e-3,
    "g": 1e-3,  # mass, kg
    "gf": GF,  # force, N
    "gf/mm": GF / 1e-3,  # stiffness, N/m
    "N s/m": 1.0,
    "kg m^2": 1.0,
    "N m/rad": 1.0,
    "N m s/rad": 1.0,
    "L0": 1.0,
    "L0/s": 1.0,
    "s": 1.0,
    "-": 1.0,
}


@dataclass(frozen=True)
class _Spec:
    unit: str
    kind: str = "float"  # float | vec3 | bool | choice
    lo: float = -math.inf
    hi: float = math.inf
    lo_open: bool = False  # True: value must be > lo
    choices: tuple = ()

    def describe(self) -> str:
        if self.kind == "bool":
            return "true or false"
        if self.kind == "choice":
            return "one of " + ", ".join(repr(c) for c in self.choices)
        left = "(" if self.lo_open else "["
        what = "3 finite numbers, each in " if self.kind == "vec3" else ""
        return f"{what}{left}{self.lo:g}, {self.hi:g}] {self.unit}"


_POS = dict(lo=0.0, lo_open=True)
_NONNEG = dict(lo=0.0)
# Moving bodies: MuJoCo refuses a mass or inertia below mjMINVAL (1e-15, SI) when it compiles, so
# the floors sit far above it (and far below any physical value: globe 7.5 g, 4.3e-7 kg m^2).
_MASS_FLOOR_G, _INERTIA_FLOOR = 1e-3, 1e-12

_SCHEMA: dict[str, dict[str, _Spec]] = {
    "simulation": {
        "timestep": _Spec("ms", lo=0.001, hi=2.0),
        "integrator": _Spec("-", kind="choice", choices=("discrete", "implicitfast", "implicit", "rk4", "euler")),
    },
    "globe": {
        "radius": _Spec("mm", lo=5.0, hi=20.0),
        "mass": _Spec("g", lo=_MASS_FLOOR_G, hi=50.0),
        "inertia": _Spec("kg m^2", lo=_INERTIA_FLOOR, hi=1e-4),
    },
    "orbital_tissue": {
        "stiffness": _Spec("N m/rad", kind="vec3", **_NONNEG, hi=1.0),
        "damping": _Spec("N m s/rad", kind="vec3", **_NONNEG, hi=1.0),
        "slow_compliance_fraction": _Spec("-", lo=0.0, hi=0.9),
        "slow_time_constant": _Spec("ms", **_POS, hi=60000.0),
        "node_inertia": _Spec("kg m^2", lo=_INERTIA_FLOOR, hi=1e-4),
    },
    "activation": {
        "dynamics": _Spec("-", kind="choice", choices=("linear", "muscle", "none")),
        "tau_activation": _Spec("ms", **_POS, hi=200.0),
        "tau_deactivation": _Spec("ms", **_POS, hi=200.0),
        "actearly": _Spec("-", kind="bool"),
    },
    "muscle_curves": {
        "fl_min": _Spec("L0", lo=0.0, hi=0.99),
        "fl_max": _Spec("L0", lo=1.01, hi=5.0),
        "fv_max": _Spec("-", lo=1.0, hi=3.0),
        "vmax_scale": _Spec("-", lo=0.0, lo_open=True, hi=20.0),
        "passive_slack": _Spec("L0", lo=0.0, hi=2.0),
        "passive_one_force": _Spec("L0", lo=0.0, lo_open=True, hi=5.0),
        "passive_damping": _Spec("s", **_NONNEG, hi=1.0),
    },
    "layers": {
        "ol_force_fraction": _Spec("-", lo=0.0, lo_open=True, hi=0.95),
        "ol_primary_length": _Spec("L0", lo=0.3, hi=1.7),
        "vertical_rectus_ol_fraction": _Spec("-", **_NONNEG, hi=0.95),
        "inferior_oblique_ol_fraction": _Spec("-", **_NONNEG, hi=0.95),
        "coupling_stiffness": _Spec("gf/mm", **_NONNEG, hi=100.0),
        "coupling_damping": _Spec("N s/m", **_NONNEG, hi=10.0),
        "coupling_pulls_only": _Spec("-", kind="bool"),
    },
}
# Sections a parameter file may leave out (older files, the monocular plant): the plant that needs
# one raises ValueError naming it.
_OPTIONAL_SCHEMA: dict[str, dict[str, _Spec]] = {
    "head": {
        # Dodgson 2004: 45-80 mm likely includes (almost) all adults
        "interocular_distance": _Spec("mm", lo=45.0, hi=80.0),
    },
}
_MUSCLE_SCHEMA = {
    "origin": _Spec("mm", kind="vec3", lo=-60.0, hi=60.0),
    "pulley": _Spec("mm", kind="vec3", lo=-60.0, hi=60.0),
    "insertion": _Spec("mm", kind="vec3", lo=-60.0, hi=60.0),
    "max_force": _Spec("gf", **_POS, hi=1000.0),
    # a floor far below any eye muscle's fibres (UPAT: 40-50 mm) and far above what the strand's
    # quadratic passive constant, max_force / (strain * optimal_length)^2, can take without overflow
    "optimal_length": _Spec("mm", lo=1.0, hi=100.0),
    "tendon_slack": _Spec("mm", **_NONNEG, hi=100.0),
    "vmax": _Spec("L0/s", **_POS, hi=100.0),
}
_PULLEY_SCHEMA = {
    "length": _Spec("mm", **_POS, hi=20.0),
    "radius": _Spec("mm", **_POS, hi=10.0),
    "clearance": _Spec("mm", **_POS, hi=5.0),
    "mass": _Spec("g", **_POS, hi=10.0),
    "follower_mass": _Spec("g", **_POS, hi=10.0),
    "damping": _Spec("N s/m", **_NONNEG, hi=100.0),
    "follower_damping": _Spec("N s/m", **_NONNEG, hi=100.0),
    "outer_anterior_offset": _Spec("mm", kind="vec3", lo=-30.0, hi=30.0),
    "outer_posterior_offset": _Spec("mm", kind="vec3", lo=-30.0, hi=30.0),
    "outer_anterior_stiffness": _Spec("gf/mm", **_NONNEG, hi=1000.0),
    "outer_posterior_stiffness": _Spec("gf/mm", **_NONNEG, hi=1000.0),
    "outer_prestrain": _Spec("-", lo=0.0, hi=0.9),
    "inner_offset": _Spec("mm", kind="vec3", lo=-10.0, hi=10.0),
    "inner_stiffness": _Spec("gf/mm", **_NONNEG, hi=1000.0),
    "inner_prestrain": _Spec("-", lo=0.0, hi=0.9),
}
_TETHER_SCHEMA = {
    "sideways_stiffness": _Spec("gf/mm", **_NONNEG, hi=1000.0),
}
_COMPARTMENT_SCHEMA = {
    # the superior compartment's share of the muscle's force (each layer); the inferior has the rest
    "superior_fraction": _Spec("-", lo=0.05, hi=0.95),
    # the insertion's width along the limbus; each compartment inserts at the centre of its half
    "insertion_width": _Spec("mm", **_POS, hi=20.0),
}
_GROUPS = {"muscles": (MUSCLES, _MUSCLE_SCHEMA), "pulleys": (PULLEY_MUSCLES, _PULLEY_SCHEMA),
           "tethers": (PULLEY_MUSCLES, _TETHER_SCHEMA), "compartments": (COMPARTMENT_MUSCLES, _COMPARTMENT_SCHEMA)}
_REQUIRED = {"muscles": MUSCLES, "pulleys": LAYERED_MUSCLES, "tethers": (),  # SR/IR tubes, tethers: optional
             "compartments": ()}  # only the compartment variant needs one


class ParameterError(ValueError):
    """A parameter file or override is invalid; the message names the parameter."""


@dataclass(frozen=True)
class Quantity:
    """One parameter value as written in the file, with its unit and provenance."""

    value: Any
    unit: str
    status: str
    source: str

    @property
    def si(self):
        """The value in SI units (float, bool, str or a float64 array of 3)."""
        if isinstance(self.value, (bool, str)):
            return self.value
        factor = _SI[self.unit]
        if isinstance(self.value, list):
            return np.asarray(self.value, dtype=float) * factor
        return float(self.value) * factor


def _check_quantity(path: str, raw: Any, spec: _Spec) -> Quantity:
    if not isinstance(raw, Mapping):
        raise ParameterError(f"{path}: expected a table {{value, unit, status, source}}, got {raw!r}")
    extra = set(raw) - {"value", "unit", "status", "source"}
    if extra:
        raise ParameterError(f"{path}: unknown field(s) {sorted(extra)}; allowed: value, unit, status, source")
    for field in ("value", "unit", "status", "source"):
        if field not in raw:
            raise ParameterError(f"{path}: missing field {field!r}")
    if raw["unit"] != spec.unit:
        raise ParameterError(f"{path}: unit must be {spec.unit!r}, got {raw['unit']!r}")
    if raw["status"] not in STATUSES:
        raise ParameterError(f"{path}: status must be one of {STATUSES}, got {raw['status']!r}")
    if not isinstance(raw["source"], str) or not raw["source"].strip():
        raise ParameterError(f"{path}: source must be a non-empty string")
    value = raw["value"]
    bad = f"{path} = {value!r} is invalid; allowed: {spec.describe()}"
    if spec.kind == "bool":
        if isinstance(value, np.bool_):
            value = bool(value)
        if not isinstance(value, bool):
            raise ParameterError(bad)
    elif spec.kind == "choice":
        if value not in spec.choices:
            raise ParameterError(bad)
    else:
        items = value if spec.kind == "vec3" else [value]
        if spec.kind == "vec3" and (not isinstance(value, list) or len(value) != 3):
            raise ParameterError(bad)
        for x in items:
            if isinstance(x, (bool, np.bool_)) or not isinstance(x, (int, float, np.integer, np.floating)):
                raise ParameterError(bad)
            if not math.isfinite(x):
                raise ParameterError(bad)
            if x < spec.lo or x > spec.hi or (spec.lo_open and x <= spec.lo):
                raise ParameterError(bad)
        value = [float(x) for x in value] if spec.kind == "vec3" else float(value)
    return Quantity(value, raw["unit"], raw["status"], raw["source"])


def _check_section(path: str, raw: Any, schema: dict[str, _Spec]) -> dict[str, Quantity]:
    if not isinstance(raw, Mapping):
        raise ParameterError(f"{path}: expected a table")
    unknown = sorted(set(raw) - set(schema))
    if unknown:
        raise ParameterError(f"{path}: unknown parameter(s) {unknown}; allowed: {sorted(schema)}")
    missing = sorted(set(schema) - set(raw))
    if missing:
        raise ParameterError(f"{path}: missing parameter(s) {missing}")
    return {k: _check_quantity(f"{path}.{k}", raw[k], spec) for k, spec in schema.items()}


class PlantParams:
    """Validated parameter tree: ``params["globe"]["radius"].si``, ``params.muscles["LR"]``."""

    def __init__(self, raw: Mapping[str, Any], origin: str = "<dict>"):
        self.origin = origin
        self.raw = copy.deepcopy(dict(raw))
        allowed = {"meta", *_SCHEMA, *_OPTIONAL_SCHEMA, *_GROUPS}
        unknown = sorted(set(raw) - allowed)
        if unknown:
            raise ParameterError(f"{origin}: unknown section(s) {unknown}; allowed: {sorted(allowed)}")
        self.meta = dict(raw.get("meta", {}))
        self.sections: dict[str, dict[str, Quantity]] = {}
        for name, schema in _SCHEMA.items():
            if name not in raw:
                raise ParameterError(f"{origin}: missing section [{name}]")
            self.sections[name] = _check_section(name, raw[name], schema)
        for name, schema in _OPTIONAL_SCHEMA.items():  # only the sections the file has
            if name in raw:
                self.sections[name] = _check_section(name, raw[name], schema)
        self.groups: dict[str, dict[str, dict[str, Quantity]]] = {}
        for group, (names, schema) in _GROUPS.items():
            table = raw.get(group, {} if not _REQUIRED[group] else None)
            if not isinstance(table, Mapping):
                raise ParameterError(f"{origin}: missing section [{group}]")
            unknown = sorted(set(table) - set(names))
            if unknown:
                raise ParameterError(f"{group}: unknown entry {unknown}; allowed: {list(names)}")
            missing = [n for n in _REQUIRED[group] if n not in table]
            if missing:
                raise ParameterError(f"{group}: missing entry {missing}; every one of {list(_REQUIRED[group])} "
                                     "is required")
            self.groups[group] = {n: _check_section(f"{group}.{n}", table[n], schema) for n in names if n in table}
        a = self.sections["muscle_curves"]
        if a["passive_one_force"].value <= a["passive_slack"].value:
            raise ParameterError(
                "muscle_curves.passive_one_force must exceed muscle_curves.passive_slack "
                f"({a['passive_one_force'].value} <= {a['passive_slack'].value})"
            )
        validate_geometry(self)  # degenerate geometry would hang MuJoCo's compiler

    def __getitem__(self, section: str) -> dict[str, Quantity]:
        if section in self.sections:
            return self.sections[section]
        return self.groups[section]  # type: ignore[return-value]

    @property
    def muscles(self) -> dict[str, dict[str, Quantity]]:
        return self.groups["muscles"]

    @property
    def pulleys(self) -> dict[str, dict[str, Quantity]]:
        return self.groups["pulleys"]

    @property
    def tethers(self) -> dict[str, dict[str, Quantity]]:
        """Transverse tethers of the pulley tubes (``[tethers.<M>]``, optional; only SR and IR have one)."""
        return self.groups["tethers"]

    def get(self, path: str) -> Quantity:
        """Quantity by dotted path, e.g. ``"pulleys.LR.outer_prestrain"``."""
        parts = path.split(".")
        node: Any = self
        try:
            for p in parts:
                node = node[p]
        except (KeyError, TypeError):
            raise ParameterError(f"unknown parameter {path!r}") from None
        if not isinstance(node, Quantity):
            raise ParameterError(f"{path!r} is a section, not a parameter")
        return node

    def with_overrides(self, overrides: Mapping[str, Any]) -> "PlantParams":
        """A new, re-validated parameter set with ``{"dotted.path": value}`` replaced (file units)."""
        raw = copy.deepcopy(self.raw)
        for path, value in overrides.items():
            self.get(path)  # raises for unknown paths
            node = raw
            *parents, leaf = path.split(".")
            for p in parents:
                node = node[p]
            if isinstance(value, (np.bool_, np.integer, np.floating)):
                value = value.item()  # numpy scalars (np.float32 ...) are accepted as plain numbers
            node[leaf] = dict(node[leaf], value=list(value) if isinstance(value, (tuple, np.ndarray)) else value)
            if isinstance(node[leaf]["value"], list):
                node[leaf]["value"] = [float(x) for x in node[leaf]["value"]]
        return PlantParams(raw, origin=f"{self.origin} + overrides")

    def items(self):
        """Yield ``(dotted_path, Quantity)`` for every parameter, in file order."""
        for name, sec in self.sections.items():
            for k, q in sec.items():
                yield f"{name}.{k}", q
        for group, entries in self.groups.items():
            for n, sec in entries.items():
                for k, q in sec.items():
                    yield f"{group}.{n}.{k}", q


def default_params_path() -> Path:
    return Path(str(resources.files("oculomotor_env.params").joinpath("plant_default.toml")))


def load_params(path: str | Path | None = None, overrides: Mapping[str, Any] | None = None) -> PlantParams:
    """Load and validate a parameter file (the packaged default when ``path`` is None)."""
    path = Path(path) if path is not None else default_params_path()
    try:
        with open(path, "rb") as f:
            raw = tomllib.load(f)
    except tomllib.TOMLDecodeError as e:
        raise ParameterError(f"{path}: not valid TOML ({e})") from None
    except UnicodeDecodeError as e:
        raise ParameterError(f"{path}: not a UTF-8 text file ({e.reason} at byte {e.start}); TOML must be UTF-8") from None
    except IsADirectoryError:
        raise ParameterError(f"{path}: is a directory, not a parameter file") from None
    except OSError as e:
        raise ParameterError(f"{path}: cannot read the parameter file ({e.strerror or e})") from None
    params = PlantParams(raw, origin=str(path))
    return params.with_overrides(overrides) if overrides else params
