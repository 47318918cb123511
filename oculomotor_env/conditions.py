"""Clinical conditions (palsies) and surgeries as data, applied to a plant.

The named entries live in ``oculomotor_env/params/conditions.toml`` (each number with unit, status
and source, checked on load like the plant's parameter file). ``Plant(condition=...)``,
``BinocularPlant(condition=...)`` and the ``condition`` argument of every env take:

* a name from that file (``"abducens_palsy_complete"``, ``"mr_recession_6mm"``, ...),
* a :class:`Condition` or a :class:`Surgery` made in code (any gain, any amount), or
* a list of those (a palsy and a surgery, say), applied in order;

and, for two eyes, a mapping from the eye (``"R"``, ``"L"``) to any of these.

**A palsy** (:class:`Condition`) scales the active force of every strand of its muscles by
``force_gain`` (the MuJoCo muscle actuator's peak force); the passive elasticity and viscosity of
the strands stay. Under the plant's activation dynamics (linear or none) the active force is
proportional to the activation, which follows the innervation linearly, so a loss of innervation
gain and a loss of active force are the same: one number covers both.

**A surgery** (:class:`Surgery`) changes the muscle's parameters before the model is built:

* *recession* by ``amount_mm``: the insertion moves backwards along the globe, on the great circle
  through it and the posterior pole, by that arc length (on the sphere through the insertion);
* *resection* by ``amount_mm``: the tendon slack length shortens by that much (the muscle is
  shortened and reattached at its insertion).

Both act on the muscle's global layer (the layer inserting on the sclera); a bilaminar rectus's
orbital layer keeps its pulley insertion. The layer coupling's rest length is set, as always, in
primary position of the operated plant.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Iterable, Mapping

import numpy as np

from oculomotor_env.params import COMPARTMENTS, MUSCLES, STATUSES, ParameterError

__all__ = ["Condition", "Surgery", "load_conditions", "resolve_conditions", "conditions_path",
           "surgery_overrides", "apply_palsies", "describe"]

PROCEDURES = ("recession", "resection")
#: Largest allowed amounts (mm): beyond any clinical dose, and within what the geometry takes.
MAX_RECESSION_MM = 15.0
MAX_RESECTION_MM = 15.0


@dataclass(frozen=True)
class Condition:
    """A neurogenic palsy: the active force of every strand of ``muscles`` times ``force_gain`` (in [0, 1]).

    ``compartment`` (``"superior"`` or ``"inferior"``): a compartmental palsy, of that compartment's
    strands only (its GL and OL); it needs a plant whose muscles have compartments (the
    ``lr_compartments`` variant for the LR), and other plants refuse it."""

    name: str
    muscles: tuple[str, ...]
    force_gain: float
    description: str = ""
    status: str = "estimate"
    source: str = "made in code"
    compartment: str | None = None

    def __post_init__(self):
        bad = [m for m in self.muscles if m not in MUSCLES]
        if not self.muscles or bad:
            raise ValueError(f"condition {self.name!r}: muscles = {list(self.muscles)!r}; need one or more of {list(MUSCLES)}")
        g = self.force_gain
        if not (isinstance(g, (int, float)) and math.isfinite(g) and 0.0 <= g <= 1.0):
            raise ValueError(f"condition {self.name!r}: force_gain = {g!r}; allowed: a number in [0, 1]")
        if self.compartment is not None and self.compartment not in COMPARTMENTS:
            raise ValueError(f"condition {self.name!r}: compartment = {self.compartment!r}; allowed: "
                             f"{', '.join(COMPARTMENTS)} (or none, the whole muscle)")


@dataclass(frozen=True)
class Surgery:
    """A recession (insertion moved back along the globe) or a resection (tendon shortened) by ``amount_mm``."""

    name: str
    procedure: str
    muscle: str
    amount_mm: float
    description: str = ""
    status: str = "estimate"
    source: str = "made in code"

    def __post_init__(self):
        if self.procedure not in PROCEDURES:
            raise ValueError(f"surgery {self.name!r}: procedure = {self.procedure!r}; allowed: {', '.join(PROCEDURES)}")
        if self.muscle not in MUSCLES:
            raise ValueError(f"surgery {self.name!r}: muscle = {self.muscle!r}; allowed: {list(MUSCLES)}")
        hi = MAX_RECESSION_MM if self.procedure == "recession" else MAX_RESECTION_MM
        a = self.amount_mm
        if not (isinstance(a, (int, float)) and math.isfinite(a) and 0.0 < a <= hi):
            raise ValueError(f"surgery {self.name!r}: amount_mm = {a!r}; allowed: (0, {hi:g}] mm for a {self.procedure}")


def conditions_path() -> Path:
    return Path(str(resources.files("oculomotor_env.params").joinpath("conditions.toml")))


def _quantity(path: str, raw, unit: str) -> tuple[float, str, str]:
    if not isinstance(raw, Mapping) or set(raw) != {"value", "unit", "status", "source"}:
        raise ParameterError(f"{path}: expected a table {{value, unit, status, source}}, got {raw!r}")
    if raw["unit"] != unit:
        raise ParameterError(f"{path}: unit must be {unit!r}, got {raw['unit']!r}")
    if raw["status"] not in STATUSES:
        raise ParameterError(f"{path}: status must be one of {STATUSES}, got {raw['status']!r}")
    if not isinstance(raw["source"], str) or not raw["source"].strip():
        raise ParameterError(f"{path}: source must be a non-empty string")
    v = raw["value"]
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ParameterError(f"{path}: value must be a number, got {v!r}")
    return float(v), raw["status"], raw["source"]


def _entry(origin: str, kind: str, name: str, raw) -> Condition | Surgery:
    where = f"{origin}: [{kind}.{name}]"
    if not isinstance(raw, Mapping):
        raise ParameterError(f"{where}: expected a table")
    allowed = {"description", "muscles", "force_gain"} if kind == "conditions" else \
        {"description", "procedure", "muscle", "amount"}
    optional = {"compartment"} if kind == "conditions" else set()
    unknown, missing = sorted(set(raw) - allowed - optional), sorted(allowed - set(raw))
    if unknown:
        raise ParameterError(f"{where}: unknown field(s) {unknown}; allowed: {sorted(allowed | optional)}")
    if missing:
        raise ParameterError(f"{where}: missing field(s) {missing}")
    try:
        if kind == "conditions":
            g, status, source = _quantity(f"{where}.force_gain", raw["force_gain"], "1")
            return Condition(name, tuple(raw["muscles"]), g, str(raw["description"]), status, source,
                             raw.get("compartment"))
        a, status, source = _quantity(f"{where}.amount", raw["amount"], "mm")
        return Surgery(name, str(raw["procedure"]), str(raw["muscle"]), a, str(raw["description"]), status, source)
    except ValueError as e:  # the dataclasses' own checks, with the file named
        if isinstance(e, ParameterError):
            raise
        raise ParameterError(f"{where}: {e}") from None


def load_conditions(path: str | Path | None = None) -> dict[str, Condition | Surgery]:
    """The named conditions and surgeries of a conditions file (the packaged one by default), checked:
    a fault raises :class:`~oculomotor_env.params.ParameterError` naming the file and the entry."""
    path = Path(path) if path is not None else conditions_path()
    try:
        raw = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as e:
        raise ParameterError(f"{path}: not valid TOML ({e})") from None
    except (OSError, UnicodeDecodeError) as e:
        raise ParameterError(f"{path}: cannot read the conditions file ({e})") from None
    unknown = sorted(set(raw) - {"meta", "conditions", "surgeries"})
    if unknown:
        raise ParameterError(f"{path}: unknown section(s) {unknown}; allowed: meta, conditions, surgeries")
    out: dict[str, Condition | Surgery] = {}
    for kind in ("conditions", "surgeries"):
        for name, entry in raw.get(kind, {}).items():
            if name in out:
                raise ParameterError(f"{path}: {name!r} is both a condition and a surgery")
            out[name] = _entry(str(path), kind, name, entry)
    if not out:
        raise ParameterError(f"{path}: no [conditions.*] or [surgeries.*] entry")
    return out


def resolve_conditions(spec) -> tuple[Condition | Surgery, ...]:
    """The conditions and surgeries that ``spec`` names (module docstring), in order; () for None."""
    if spec is None:
        return ()
    if isinstance(spec, Mapping) or not isinstance(spec, (str, Condition, Surgery, Iterable)):
        raise ValueError(f"condition = {spec!r}; need a name, a Condition, a Surgery, or a list of them")
    items = [spec] if isinstance(spec, (str, Condition, Surgery)) else list(spec)
    named = None
    out = []
    for item in items:
        if isinstance(item, str):
            named = named if named is not None else load_conditions()
            if item not in named:
                raise ValueError(f"condition = {item!r} is not a named condition or surgery; allowed: {sorted(named)}")
            item = named[item]
        if not isinstance(item, (Condition, Surgery)):
            raise ValueError(f"condition entry {item!r}; need a name, a Condition or a Surgery")
        out.append(item)
    return tuple(out)


def _recessed(insertion_mm, amount_mm: float) -> list[float]:
    """The insertion moved by an arc of ``amount_mm`` towards the posterior pole (-x), on the sphere through it."""
    p = np.asarray(insertion_mm, dtype=float)
    r = float(np.linalg.norm(p))
    axis = np.cross(p, [-1.0, 0.0, 0.0])
    n = float(np.linalg.norm(axis))
    if n < 1e-9 * r:
        raise ValueError(f"insertion {p.tolist()} lies on the anteroposterior axis: no recession direction")
    k, theta = axis / n, amount_mm / r
    # Rodrigues' rotation of p about k by theta (k is perpendicular to p)
    q = p * math.cos(theta) + np.cross(k, p) * math.sin(theta)
    return q.tolist()


def surgery_overrides(params, items) -> dict:
    """``{"dotted.path": value}`` parameter overrides of the surgeries among ``items`` (later ones on
    top of earlier ones), for :meth:`PlantParams.with_overrides`."""
    insertion = {m: list(params.muscles[m]["insertion"].value) for m in MUSCLES}
    slack = {m: float(params.muscles[m]["tendon_slack"].value) for m in MUSCLES}
    touched: dict[str, object] = {}
    for s in items:
        if not isinstance(s, Surgery):
            continue
        if s.procedure == "recession":
            insertion[s.muscle] = _recessed(insertion[s.muscle], s.amount_mm)
            touched[f"muscles.{s.muscle}.insertion"] = insertion[s.muscle]
        else:
            if s.amount_mm >= slack[s.muscle]:
                raise ValueError(f"surgery {s.name!r}: a {s.amount_mm:g} mm resection of {s.muscle} leaves no tendon "
                                 f"(its tendon slack length is {slack[s.muscle]:g} mm); allowed: below that")
            slack[s.muscle] -= s.amount_mm
            touched[f"muscles.{s.muscle}.tendon_slack"] = slack[s.muscle]
    return touched


def apply_palsies(model, spec, strand_names, items, offset: int = 0, prefix: str = "") -> None:
    """Scale the active force of the strands of the palsied muscles among ``items`` in the compiled
    ``model`` (actuators ``offset`` .. ``offset + len(strand_names)``, in ``strand_names`` order) and
    in its ``spec`` (actuators ``prefix + name``), so that the model's XML, which keys the start-state
    cache, says so too."""
    from oculomotor_env.model import strand_compartment, strand_muscle

    for c in items:
        if not isinstance(c, Condition):
            continue
        if c.compartment is not None:
            split = {strand_muscle(n) for n in strand_names if strand_compartment(n) is not None}
            lacking = [m for m in c.muscles if m not in split]
            if lacking:
                raise ValueError(f"condition {c.name!r} is a palsy of the {c.compartment} compartment of "
                                 f"{', '.join(lacking)}, which this plant does not split into compartments; "
                                 "use variant='lr_compartments' (the LR's compartments)")
        for i, name in enumerate(strand_names):
            if strand_muscle(name) in c.muscles and c.compartment in (None, strand_compartment(name)):
                model.actuator_gainprm[offset + i, 2] *= c.force_gain  # the muscle's peak active force (N)
                spec.actuator(prefix + name).gainprm[2] *= c.force_gain


def describe(items) -> str:
    """One line naming the applied conditions and surgeries (for reports)."""
    parts = []
    for c in items:
        if isinstance(c, Condition):
            where = ", ".join(c.muscles) + (f" {c.compartment} compartment" if c.compartment else "")
            parts.append(f"{c.name} ({where} active force x {c.force_gain:g})")
        else:
            parts.append(f"{c.name} ({c.muscle} {c.procedure} {c.amount_mm:g} mm)")
    return "; ".join(parts) if parts else "none"
