"""Build the bilaminar active-pulley eye plant as a MuJoCo model with ``mujoco.MjSpec``.

This is the one place for every geometric and mechanical choice. The mapping of the paper's
elements (Wei, Mutawak & Demer, "Biomechanical modeling of actively controlled rectus
extraocular muscle pulleys") onto MuJoCo:

========================  ======================================================================
Paper                     MuJoCo
========================  ======================================================================
globe                     body ``globe`` with a ball joint at the globe centre (the world origin)
orbital tissue            per axis of the rotation vector (torsional x, vertical y, horizontal z)
                          a linear spring-damper: 3 passive actuators (gain 0, affine bias) on
                          the ball joint; or, with ``slow_compliance_fraction`` > 0, two Voigt
                          elements in series: globe -> small-inertia ``orbital_node`` (site
                          transmission relative to the node) -> orbit (joint actuators)
contractile strand        spatial tendon + MuJoCo ``muscle`` actuator (FL, FV; active force
                          only) + one-sided quadratic tendon spring (the passive element) +
                          linear tendon damping (muscle viscosity, ``passive_damping``)
GL strand (LR, MR)        annulus -> posterior and anterior via points inside the pulley tube
                          -> wraps the globe (sphere + world-fixed side site) -> scleral insertion
OL strand (LR, MR)        annulus -> OL insertion on the outer wall of the pulley tube
pulley tube               body ``<M>_tube`` on 3 slide joints (tube frame: axial, vertical,
                          outward) at the dataset's pulley point
transverse tether         (four_recti: SR, IR) a linear spring on the tube's sideways slide (its
                          frame's v axis), at rest in the primary position: holds the tube's
                          transverse position, adds nothing to its AP travel
outer suspensions (4)     tendons from fixed orbital-wall sites to the tube ends, superior and
                          inferior; linear one-sided springs, prestrained so they are taut
inner suspensions (4)     two followers (posterior, anterior) inside the tube carry the GL via
                          points on 2 transverse slide joints each, limited by the tube wall
                          (``clearance``: the GL can never leave the tube) and centred by a
                          superior and an inferior spring tendon each; the GL slides through
                          the via points freely (longitudinal travel)
layer coupling (LR, MR)   spring-damper tendon along the GL's path anterior of the tube
                          (anterior follower -> globe wrap -> insertion): the shear between the
                          GL and its tube (``coupling_stiffness``, ``coupling_damping``; 0 = none)
SR, IR orbital layers     insert on their (fixed) pulleys: only ``1 - vertical_rectus_ol_fraction``
                          of the maximal force reaches the globe
tendon (GL, SR, IR, SO)   rigid: tendon slack length enters the muscle's length normalisation
activation                MuJoCo muscle activation dynamics (tau_act, tau_deact) or none
========================  ======================================================================

One eye is built by :func:`build_plant_model` (the right eye of the parameter file, or with
``side="left"`` its mirror image: every point y -> -y). Two eyes: :func:`build_binocular_model`
attaches the monocular spec of each side to a head spec at its globe centre (``head.interocular_distance``
apart) under the prefix ``R_`` or ``L_``: the same builders, composed, not a second copy of them.

Muscle length mapping: ``lengthrange = [l_ts + 0.5 l_opt, l_ts + 1.5 l_opt]`` with ``range =
[0.5, 1.5]`` makes MuJoCo's L0 equal l_opt and its normalised length ``(L - l_ts) / l_opt``: a
rigid-tendon Hill muscle (shared/notes/ecosystem.md).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Mapping

import mujoco
import numpy as np

from oculomotor_env.params import (COMPARTMENTS, DEFAULT_VARIANT, LAYERED_MUSCLES, MUSCLES, VARIANT_COMPARTMENTS,
                                   VARIANTS, PlantParams, load_params)


COMPARTMENT_SUFFIX = {c: c[0].upper() for c in COMPARTMENTS}
"""A compartment's strand-name suffix: ``LR_GLS``, ``LR_OLS`` (superior), ``LR_GLI``, ``LR_OLI`` (inferior)."""


def layer_pairs(m: str, compartmented: tuple[str, ...] = ()) -> tuple[tuple[str, str], ...]:
    """The (GL, OL) strand names of a bilaminar rectus: one pair, or one per compartment (superior first)."""
    if m in compartmented:
        return tuple((f"{m}_GL{x}", f"{m}_OL{x}") for x in COMPARTMENT_SUFFIX.values())
    return ((f"{m}_GL", f"{m}_OL"),)


def strand_names(layered: tuple[str, ...] = LAYERED_MUSCLES, compartmented: tuple[str, ...] = ()) -> tuple[str, ...]:
    """The contractile strands of a plant whose recti ``layered`` are bilaminar: in MUSCLES order,
    a bilaminar muscle's GL before its OL; a rectus in ``compartmented`` has that pair per compartment
    (``LR_GLS, LR_OLS, LR_GLI, LR_OLI``)."""
    return tuple(n for m in MUSCLES
                 for n in ([x for pair in layer_pairs(m, compartmented) for x in pair] if m in layered else (m,)))


def strand_muscle(name: str) -> str:
    """The muscle a strand belongs to (``"LR_GLS"`` -> ``"LR"``; a binocular name's eye prefix is dropped)."""
    parts = name.split("_")
    return parts[1] if parts[0] in EYES and len(parts) > 1 and parts[1] in MUSCLES else parts[0]


def strand_compartment(name: str) -> str | None:
    """The compartment of a compartment strand (``"LR_GLS"`` -> ``"superior"``), else None."""
    layer = name.split("_")[-1]
    for c, x in COMPARTMENT_SUFFIX.items():
        if layer in (f"GL{x}", f"OL{x}"):
            return c
    return None


def variant_muscles(variant: str) -> tuple[str, ...]:
    """The bilaminar recti of a plant variant (``VARIANTS``); raises ValueError naming the allowed ones."""
    if variant not in VARIANTS:
        raise ValueError(f"variant = {variant!r}; allowed: {', '.join(repr(v) for v in VARIANTS)}")
    return VARIANTS[variant]


def variant_compartments(variant: str) -> tuple[str, ...]:
    """The recti of a plant variant split into superior and inferior compartments (``VARIANT_COMPARTMENTS``)."""
    variant_muscles(variant)
    return VARIANT_COMPARTMENTS[variant]


STRANDS = strand_names(LAYERED_MUSCLES)
"""Contractile strands of the default plant, in the order used everywhere (innervation, activation,
tension): LR_GL, LR_OL, MR_GL, MR_OL, SR, IR, SO, IO. The ``four_recti`` variant has 12:
:func:`strand_names` of ``VARIANTS["four_recti"]``."""

VERTICAL_RECTI = ("SR", "IR")

SIDES = ("right", "left")
"""The eyes a plant can be built for: the parameter file describes the right eye; the left eye is its
mirror image across the head's mid-sagittal plane (the x-z plane: y -> -y, nasal and temporal swapped)."""
SIDE_NASAL = {"right": 1.0, "left": -1.0}
EYES = ("R", "L")
"""The eyes of the binocular plant in the order used everywhere (names, innervations, readout rows):
all of the right eye, then all of the left. Each eye's element names carry its letter as a prefix
(``R_LR_GL``, ``L_LR_GL``)."""
EYE_SIDES = {"R": "right", "L": "left"}


def check_side(side: str) -> str:
    """``side`` if it is one of :data:`SIDES`, else ValueError naming the allowed ones."""
    if side not in SIDES:
        raise ValueError(f"side = {side!r}; allowed: {', '.join(repr(s) for s in SIDES)}")
    return side


def binocular_strand_names(layered: tuple[str, ...] = LAYERED_MUSCLES, compartmented: tuple[str, ...] = ()) -> tuple[str, ...]:
    """The strands of the binocular plant: :func:`strand_names` of each eye, prefixed with the eye's
    letter, all of the right eye (``R_``) then all of the left (``L_``)."""
    return tuple(f"{e}_{n}" for e in EYES for n in strand_names(layered, compartmented))

SUSPENSION_KINDS = (
    "outer_anterior_superior",
    "outer_anterior_inferior",
    "outer_posterior_superior",
    "outer_posterior_inferior",
    "inner_anterior_superior",
    "inner_anterior_inferior",
    "inner_posterior_superior",
    "inner_posterior_inferior",
)
def _sides(m: str) -> tuple[str, str]:
    """The names of a tube's two sides along its frame's second axis: up and down for LR and MR;
    nasal and temporal for SR and IR (their frame's second axis is horizontal)."""
    return ("nasal", "temporal") if m in VERTICAL_RECTI else ("superior", "inferior")


def suspension_names(layered: tuple[str, ...] = LAYERED_MUSCLES) -> tuple[str, ...]:
    """The suspension tendons of the tubes of ``layered``, 8 per tube, in build order."""
    return tuple(f"{m}_{k.replace('superior', _sides(m)[0]).replace('inferior', _sides(m)[1])}"
                 for m in layered for k in SUSPENSION_KINDS)


SUSPENSIONS = suspension_names(LAYERED_MUSCLES)
"""The 16 suspension tendons of the default plant: 8 per pulley tube (LR, MR)."""

BINOCULAR_STRANDS = binocular_strand_names(LAYERED_MUSCLES)
"""The 16 contractile strands of the default binocular plant, in the order used everywhere (innervation,
activation, tension): R_LR_GL, R_LR_OL, R_MR_GL, R_MR_OL, R_SR, R_IR, R_SO, R_IO, then the same 8
with ``L_``. The ``four_recti`` variant has 20: :func:`binocular_strand_names` of its recti."""

TISSUE_AXES = ("torsional", "vertical", "horizontal")

_INTEGRATORS = {
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
    "rk4": mujoco.mjtIntegrator.mjINT_RK4,
    "euler": mujoco.mjtIntegrator.mjINT_EULER,
    "discrete": mujoco.mjtIntegrator.mjINT_DISCRETE,
}

CABLE_FLOOR = 1e-6
"""m: lower end of a damped strand's spring dead band ``springlength = [CABLE_FLOOR, slack]``.

MuJoCo (from 4.1) treats a spatial tendon with ``springlength = [0, L]`` as a cable whose
spring and damper together can only pull, and at most three times the spring force: that would
turn the strand's linear viscosity into a velocity-saturating, slack-dependent one. A floor above
zero (far below any strand length, ~20-60 mm) keeps the dead band of the passive spring and a
damper that always acts, on every MuJoCo version (MuJoCo's documented migration for this change)."""


@dataclass(frozen=True)
class StrandSpec:
    """Derived constants of one contractile strand (SI)."""

    name: str
    muscle: str
    layer: str  # "GL", "OL" or "whole"
    max_force: float  # N
    optimal_length: float  # m
    tendon_slack: float  # m
    vmax: float  # L0/s
    passive_slack_length: float  # m, MTU length where the passive force starts
    passive_k2: float  # N/m^2, passive force = k2 * (L - slack)^2 above slack
    damping: float = 0.0  # N s/m, viscous force = damping * lengthening rate
    compartment: str | None = None  # "superior" or "inferior" for a compartment strand


@dataclass(frozen=True)
class SuspensionSpec:
    name: str
    stiffness: float  # N/m
    rest_length: float  # m


@dataclass(frozen=True)
class PulleyFrame:
    """Tube frame at rest: centre (m) and rotation matrix whose columns are (axial, up, outward)."""

    centre: np.ndarray
    axes: np.ndarray


@dataclass
class PlantModel:
    """A compiled plant: the MjSpec, the MjModel and the derived constants the readouts need."""

    spec: mujoco.MjSpec
    model: mujoco.MjModel
    params: PlantParams
    strands: tuple[StrandSpec, ...]
    suspensions: tuple[SuspensionSpec, ...]
    pulley_frames: dict[str, PulleyFrame] = field(default_factory=dict)
    variant: str = DEFAULT_VARIANT
    layered: tuple[str, ...] = LAYERED_MUSCLES  # the bilaminar recti, on moving pulley tubes
    side: str = "right"  # the eye (SIDES): "left" is the parameter file's geometry mirrored
    compartmented: tuple[str, ...] = ()  # the recti split into superior and inferior compartments

    @property
    def strand_names(self) -> tuple[str, ...]:
        return strand_names(self.layered, self.compartmented)

    def to_xml(self) -> str:
        return self.spec.to_xml()

    def physics_xml(self) -> str:
        """The MJCF without the readout sensors (:data:`READOUT_SENSORS`): what determines the
        dynamics. Sensors only read the state, so the start-state cache key and the datasets'
        ``plant_model_sha256`` hash this (they are the same as before the sensors were added)."""
        return _SENSOR_BLOCK.sub("", self.to_xml())

    def readout(self, name: str) -> slice:
        """The slice of ``MjData.sensordata`` that holds readout ``name`` (:data:`READOUT_SENSORS`)."""
        m = self.model
        ids = [i for i in range(m.nsensor) if m.sensor(i).name.startswith(f"{name}:")]
        if not ids:
            raise KeyError(f"no readout sensor {name!r}; readouts: {[r[0] for r in READOUT_SENSORS]}")
        start = int(m.sensor_adr[ids[0]])
        stop = int(m.sensor_adr[ids[-1]] + m.sensor_dim[ids[-1]])
        if stop - start != sum(int(m.sensor_dim[i]) for i in ids):
            raise RuntimeError(f"readout {name!r} is not contiguous in sensordata")
        return slice(start, stop)


_SENSOR_BLOCK = re.compile(r"\s*<sensor>.*?</sensor>", re.S)

#: The readouts the envs read each step, computed by MuJoCo as sensors with the position and velocity
#: stages (in C), in this order in ``sensordata``: (name, what). Each is a copy of MjData (the tendon
#: lengths and velocities, the site positions, the globe's x axis, the ball joint's velocity) or, for
#: the head-frame angular velocity, MuJoCo's product of the globe's rotation and that velocity.
#: Sensors do not act on the dynamics; ``PlantModel.readout(name)`` gives each one's slice.
READOUT_SENSORS = (
    ("strand_length", "path length of each strand (m), strand order"),
    ("strand_velocity", "lengthening rate of each strand (m/s), strand order"),
    ("eye_angular_velocity", "globe angular velocity in the head frame (rad/s)"),
    ("pulley_position", "pulley site of each bilaminar rectus (m, head frame), layered order"),
    ("insertion_position", "scleral insertion of each bilaminar rectus (m, head frame), layered order"),
    ("gaze_direction", "the globe's x axis (line of sight) in the head frame"),
    ("eye_angular_velocity_local", "globe angular velocity in the eye frame (rad/s): the ball joint's qvel"),
)


def _add_readout_sensors(spec: mujoco.MjSpec, strands, layered) -> None:
    """The :data:`READOUT_SENSORS`, named ``<readout>:<object>``."""
    st, obj = mujoco.mjtSensor, mujoco.mjtObj
    rows = {
        "strand_length": [(st.mjSENS_TENDONPOS, obj.mjOBJ_TENDON, s) for s in strands],
        "strand_velocity": [(st.mjSENS_TENDONVEL, obj.mjOBJ_TENDON, s) for s in strands],
        "eye_angular_velocity": [(st.mjSENS_FRAMEANGVEL, obj.mjOBJ_BODY, "globe")],
        "pulley_position": [(st.mjSENS_FRAMEPOS, obj.mjOBJ_SITE, f"{m}_pulley") for m in layered],
        "insertion_position": [(st.mjSENS_FRAMEPOS, obj.mjOBJ_SITE, f"{m}_insertion") for m in layered],
        "gaze_direction": [(st.mjSENS_FRAMEXAXIS, obj.mjOBJ_BODY, "globe")],
        "eye_angular_velocity_local": [(st.mjSENS_BALLANGVEL, obj.mjOBJ_JOINT, "globe")],
    }
    for name, _ in READOUT_SENSORS:
        for kind, objtype, objname in rows[name]:
            spec.add_sensor(name=f"{name}:{objname}", type=kind, objtype=objtype, objname=objname)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def pulley_frame(origin: np.ndarray, pulley: np.ndarray, insertion: np.ndarray, vertical: bool = False,
                 nasal: float = 1.0) -> PulleyFrame:
    """Tube frame: axis = bisector of the GL directions at the pulley, outward = away from x axis.

    The columns (axial, up, outward) are orthonormal; for one tube of the two they form a
    left-handed triple (LR and MR are mirror images), so the body frame uses axial x up.
    ``vertical`` (SR, IR): the second axis is horizontal, toward the nose instead of up, so a
    vertical rectus's suspensions sit nasal and temporal of its tube. ``nasal``: the sign of the
    head frame's y toward the nose, +1 for the right eye, -1 for the (mirrored) left eye.
    """
    axial = _unit(_unit(pulley - origin) + _unit(insertion - pulley))
    radial = pulley - np.array([pulley[0], 0.0, 0.0])  # from the visual axis to the pulley
    outward = _unit(radial - radial.dot(axial) * axial)
    up = np.cross(outward, axial)
    if (nasal * up[1] if vertical else up[2]) < 0:
        up = -up
    return PulleyFrame(centre=pulley.copy(), axes=np.column_stack([axial, up, outward]))


def _look_at(target, eye) -> np.ndarray:
    """Camera quaternion looking from ``eye`` at ``target`` with the head's z up."""
    back = _unit(np.asarray(eye, float) - np.asarray(target, float))  # camera z points backwards
    right = _unit(np.cross([0.0, 0.0, 1.0], back))
    up = np.cross(back, right)
    return _mat2quat(np.column_stack([right, up, back]))


def _mat2quat(mat: np.ndarray) -> np.ndarray:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, mat.flatten())
    return q


_COLORS = {"GL": [0.75, 0.15, 0.15, 1], "OL": [0.95, 0.55, 0.1, 1], "whole": [0.7, 0.2, 0.3, 1]}


@dataclass
class _Build:
    """What the element builders share while the spec is assembled. ``side``: the eye the elements
    are built for; ``"left"`` mirrors the parameter file's (right-eye) points across the head's
    mid-sagittal plane (y -> -y), which swaps nasal and temporal."""

    spec: mujoco.MjSpec
    p: PlantParams
    globe: mujoco.MjsBody
    strands: list = field(default_factory=list)
    suspensions: list = field(default_factory=list)
    frames: dict = field(default_factory=dict)
    side: str = "right"
    compartmented: tuple[str, ...] = ()  # the recti built with superior and inferior compartments

    @property
    def nasal(self) -> float:
        """The sign of the head frame's y toward the nose: +1 right eye, -1 left eye."""
        return SIDE_NASAL[self.side]

    def mirror(self, point: np.ndarray) -> np.ndarray:
        """A point of the parameter file (right-eye geometry, head frame) for this eye."""
        return point * np.array([1.0, self.nasal, 1.0]) if self.nasal < 0 else point

    @property
    def world(self) -> mujoco.MjsBody:
        return self.spec.worldbody

    @property
    def radius(self) -> float:
        return self.p["globe"]["radius"].si


# ------------------------------------------------------------------------------ the elements
def _new_spec(p: PlantParams) -> mujoco.MjSpec:
    """Empty spec with the numerical options, visual settings and a light."""
    spec = mujoco.MjSpec()
    spec.modelname = "oculomotor_plant"
    spec.option.timestep = p["simulation"]["timestep"].si
    spec.option.integrator = _INTEGRATORS[p["simulation"]["integrator"].value]
    # Head-fixed eye: the globe rotates about its centre of mass; the tubes' weight (0.2 gf)
    # is negligible beside their suspension forces, so gravity is off.
    spec.option.gravity = [0.0, 0.0, 0.0]
    # No geom collides (every geom has contype = conaffinity = 0: the globe, cornea and tubes are
    # drawn, and the strands wrap them as tendons), so the collision pipeline finds nothing; skipping
    # it is bit-identical (tests/test_numerics.py) and saves about 6% of mj_step.
    spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    spec.compiler.autolimits = True
    spec.compiler.saveinertial = True  # the exported XML keeps the explicit masses
    spec.visual.global_.offwidth = 1280
    spec.visual.global_.offheight = 960
    spec.stat.extent = 0.08
    spec.stat.center = [-0.01, 0.0, 0.0]
    spec.worldbody.add_light(pos=[0.1, 0.0, 0.15], dir=[-0.5, 0.0, -1.0], diffuse=[0.8, 0.8, 0.8])
    return spec


def _add_globe(spec: mujoco.MjSpec, p: PlantParams) -> mujoco.MjsBody:
    """The globe: a sphere on a ball joint at the world origin, with cornea marker and gaze site."""
    radius = p["globe"]["radius"].si
    globe = spec.worldbody.add_body(name="globe", pos=[0, 0, 0])
    globe.explicitinertial = True
    globe.mass = p["globe"]["mass"].si
    globe.inertia = [p["globe"]["inertia"].si] * 3
    globe.add_joint(name="globe", type=mujoco.mjtJoint.mjJNT_BALL)
    globe.add_geom(name="globe", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[radius, 0, 0],
                   rgba=[0.95, 0.93, 0.88, 1.0], contype=0, conaffinity=0, mass=0)
    # cornea and iris markers show the line of sight (x axis of the globe)
    globe.add_geom(name="cornea", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.2 * radius, 0, 0],
                   pos=[0.88 * radius, 0, 0], rgba=[0.2, 0.35, 0.6, 1.0], contype=0, conaffinity=0, mass=0)
    globe.add_site(name="gaze", pos=[radius, 0, 0], size=[0.0005, 0, 0])
    return globe


def _add_strand(b: _Build, name: str, muscle: str, layer: str, path: list, max_force: float, l_opt: float,
                l_ts: float, vmax: float, compartment: str | None = None) -> None:
    """One contractile strand: tendon path, Hill muscle actuator, passive spring and viscosity."""
    p, spec = b.p, b.spec
    curves, act_p = p["muscle_curves"], p["activation"]
    tendon = spec.add_tendon(name=name, width=0.0007, rgba=_COLORS[layer])
    for kind, *args in path:
        if kind == "site":
            tendon.wrap_site(args[0])
        else:
            tendon.wrap_geom(args[0], args[1])
    e0, e1 = curves["passive_slack"].si, curves["passive_one_force"].si
    slack = l_ts + e0 * l_opt
    k2 = max_force / ((e1 - e0) * l_opt) ** 2
    tendon.stiffness = [0.0, k2, 0.0]  # quadratic one-sided passive element
    # muscle viscosity: linear in the path's stretch rate, F0 / L0 per unit of passive_damping
    damping = curves["passive_damping"].si * max_force / l_opt
    # not a pull-only cable (see CABLE_FLOOR); a zero slack (an OL with passive_slack 0) is no cable either
    tendon.springlength = [min(CABLE_FLOOR, slack) if damping > 0 else 0.0, slack]
    if damping > 0:
        tendon.damping = [damping, 0.0, 0.0]
    timeconst = [act_p["tau_activation"].si, act_p["tau_deactivation"].si]
    act = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_TENDON)
    act.set_to_muscle(
        timeconst=timeconst,
        tausmooth=0.0,
        range=[0.5, 1.5],
        force=max_force,
        scale=1.0,
        lmin=curves["fl_min"].si,
        lmax=curves["fl_max"].si,
        vmax=vmax,
        fpmax=1.0,  # unused: the muscle's bias is switched off below
        fvmax=curves["fv_max"].si,
    )
    act.biastype = mujoco.mjtBias.mjBIAS_NONE  # the passive element is the tendon spring above
    dynamics = act_p["dynamics"].value
    if dynamics == "linear":
        # da/dt = (u - a) / tau, integrated exactly: the force is affine in innervation
        act.dyntype = mujoco.mjtDyn.mjDYN_FILTEREXACT
        act.dynprm = [timeconst[0]] + [0.0] * 9
    elif dynamics == "none":
        act.dyntype = mujoco.mjtDyn.mjDYN_NONE
    act.actearly = bool(act_p["actearly"].value)
    act.lengthrange = [l_ts + 0.5 * l_opt, l_ts + 1.5 * l_opt]
    act.ctrllimited = True
    act.ctrlrange = [0.0, 1.0]
    b.strands.append(StrandSpec(name, muscle, layer, max_force, l_opt, l_ts, vmax, slack, k2, damping, compartment))


def _add_side_site(b: _Build, name: str, a: np.ndarray, c: np.ndarray) -> None:
    """World-fixed side site beside the arc from a to c, so the wrap never flips side."""
    d = _unit(_unit(a) + _unit(c))
    b.world.add_site(name=name, pos=list(1.6 * b.radius * d), size=[0.0003, 0, 0], group=3)


def _add_suspension(b: _Build, name: str, site_a: str, site_b: str, stiffness: float, rest_length: float) -> None:
    """A linear spring tendon that pulls only above its rest length."""
    t = b.spec.add_tendon(name=name, width=0.0003, rgba=[0.35, 0.6, 0.35, 1])
    t.wrap_site(site_a)
    t.wrap_site(site_b)
    t.stiffness = [stiffness, 0.0, 0.0]
    t.springlength = [0.0, rest_length]  # pulls only, above its rest length
    b.suspensions.append(SuspensionSpec(name, stiffness, rest_length))


def _muscle_sites(b: _Build, m: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Origin (world) and insertion (globe) sites of a muscle; returns origin, pulley, insertion (m)."""
    q = b.p.muscles[m]
    origin, pulley, insertion = (b.mirror(q[k].si) for k in ("origin", "pulley", "insertion"))
    b.world.add_site(name=f"{m}_origin", pos=list(origin), size=[0.0004, 0, 0])
    b.globe.add_site(name=f"{m}_insertion", pos=list(insertion), size=[0.0005, 0, 0], rgba=[0.2, 0.2, 0.2, 1])
    return origin, pulley, insertion


def _strand_constants(b: _Build, m: str) -> tuple[float, float, float, float]:
    """Maximal force (N), optimal length (m), tendon slack (m) and vmax (L0/s) of a muscle."""
    q = b.p.muscles[m]
    vmax = q["vmax"].si * b.p["muscle_curves"]["vmax_scale"].si
    return q["max_force"].si, q["optimal_length"].si, q["tendon_slack"].si, vmax


#: The layer parameter of each muscle whose orbital layer inserts on a pulley this model holds fixed.
FIXED_PULLEY_OL_FRACTION = {"SR": "vertical_rectus_ol_fraction", "IR": "vertical_rectus_ol_fraction",
                            "IO": "inferior_oblique_ol_fraction"}


def _add_fixed_pulley_muscle(b: _Build, m: str) -> None:
    """SR, IR, SO, IO: origin -> fixed pulley (or trochlea) -> wrap on the globe -> insertion.

    SR, IR and IO are bilaminar too: their orbital layer inserts on their pulley, which this model
    holds fixed, so only the global layer's share (1 - ``layers.vertical_rectus_ol_fraction``, or
    ``layers.inferior_oblique_ol_fraction`` for IO) of the maximal force reaches the globe.
    """
    origin, pulley, insertion = _muscle_sites(b, m)
    F, l_opt, l_ts, vmax = _strand_constants(b, m)
    if m in FIXED_PULLEY_OL_FRACTION:
        F *= 1.0 - b.p["layers"][FIXED_PULLEY_OL_FRACTION[m]].si
    b.world.add_site(name=f"{m}_pulley", pos=list(pulley), size=[0.0006, 0, 0], rgba=[0.2, 0.5, 0.2, 1])
    _add_side_site(b, f"{m}_side", pulley, insertion)
    path = [("site", f"{m}_origin"), ("site", f"{m}_pulley"), ("geom", "globe", f"{m}_side"), ("site", f"{m}_insertion")]
    _add_strand(b, m, m, "whole", path, F, l_opt, l_ts, vmax)


class _TubeFrame:
    """Tube-frame (axial, up, outward) coordinates of one pulley tube, and its body rotation."""

    def __init__(self, frame: PulleyFrame):
        axial, up, outward = frame.axes.T
        self.centre = frame.centre
        self.R = np.column_stack([axial, up, np.cross(axial, up)])  # body frame (right-handed)
        self.w_sign = float(np.sign(np.dot(self.R[:, 2], outward)))  # body z = w_sign * outward

    def local(self, a, v, w) -> np.ndarray:
        """Tube-frame (axial, up, outward) coordinates -> tube-body coordinates."""
        return np.array([a, v, self.w_sign * w])

    def to_world(self, v) -> np.ndarray:
        return self.centre + self.R @ np.asarray(v)


def _add_tube_body(b: _Build, m: str, tf: _TubeFrame) -> mujoco.MjsBody:
    """The pulley tube: a rigid sleeve on 3 slide joints, with the OL insertion on its outer wall."""
    t = b.p.pulleys[m]
    half, rad = 0.5 * t["length"].si, t["radius"].si
    tube = b.world.add_body(name=f"{m}_tube", pos=list(tf.centre), quat=list(_mat2quat(tf.R)))
    tube.explicitinertial = True
    tube.mass = t["mass"].si
    tube.inertia = [1e-10] * 3
    for axis_name, axis in zip(("axial", "vertical", "outward"), (tf.local(1, 0, 0), tf.local(0, 1, 0), tf.local(0, 0, 1))):
        tube.add_joint(name=f"{m}_tube_{axis_name}", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=list(axis),
                       damping=t["damping"].si)
    tube.add_geom(name=f"{m}_tube", type=mujoco.mjtGeom.mjGEOM_CYLINDER, fromto=[-half, 0, 0, half, 0, 0],
                  size=[rad, 0, 0], rgba=[0.3, 0.7, 0.4, 0.35], contype=0, conaffinity=0, mass=0)
    tube.add_site(name=f"{m}_pulley", pos=list(tf.local(0, 0, rad)), size=[0.0006, 0, 0], rgba=[0.1, 0.5, 0.1, 1])
    return tube


def _add_transverse_tether(b: _Build, m: str) -> None:
    """The tissue that holds a tube's transverse position (``[tethers.<M>]``, if the parameters have
    one): a linear spring on its sideways slide only, at rest in the primary position (qpos 0).

    The outer suspensions are prestrained, so stiffening them would also stiffen AP travel (by their
    tension over their length); a spring on the sideways slide leaves AP travel free."""
    if m in b.p.tethers:
        b.spec.joint(f"{m}_tube_vertical").stiffness = [b.p.tethers[m]["sideways_stiffness"].si, 0.0, 0.0]


def _add_outer_suspensions(b: _Build, m: str, tf: _TubeFrame, tube: mujoco.MjsBody) -> None:
    """4 springs from fixed orbital-wall sites to the tube wall at each end, superior and inferior."""
    t = b.p.pulleys[m]
    half, rad = 0.5 * t["length"].si, t["radius"].si
    for end, sign_a in (("anterior", 1.0), ("posterior", -1.0)):
        offset = t[f"outer_{end}_offset"].si
        k = t[f"outer_{end}_stiffness"].si
        for side, sign_v in zip(_sides(m), (1.0, -1.0)):
            attach = tf.local(sign_a * half, sign_v * rad, 0.0)
            wall = attach + tf.local(offset[0], sign_v * offset[1], offset[2])
            name = f"{m}_outer_{end}_{side}"
            tube.add_site(name=f"{name}_tube", pos=list(attach), size=[0.0003, 0, 0])
            b.world.add_site(name=f"{name}_wall", pos=list(tf.to_world(wall)), size=[0.0004, 0, 0], rgba=[0.4, 0.4, 0.4, 1])
            rest = (1.0 - t["outer_prestrain"].si) * np.linalg.norm(wall - attach)
            _add_suspension(b, name, f"{name}_wall", f"{name}_tube", k, rest)


def _add_followers(b: _Build, m: str, tf: _TubeFrame, tube: mujoco.MjsBody) -> None:
    """Two followers carry the GL via points on transverse slides limited by the tube wall,
    each centred by a superior and an inferior inner suspension."""
    t = b.p.pulleys[m]
    half, clear, inner = 0.5 * t["length"].si, t["clearance"].si, t["inner_offset"].si
    for end, sign_a in (("posterior", -1.0), ("anterior", 1.0)):
        f = tube.add_body(name=f"{m}_follower_{end}", pos=[sign_a * half, 0, 0])
        f.explicitinertial = True
        f.mass = t["follower_mass"].si
        f.inertia = [1e-11] * 3
        for axis_name, axis in (("vertical", tf.local(0, 1, 0)), ("outward", tf.local(0, 0, 1))):
            f.add_joint(
                name=f"{m}_follower_{end}_{axis_name}",
                type=mujoco.mjtJoint.mjJNT_SLIDE,
                axis=list(axis),
                range=[-clear, clear],
                limited=mujoco.mjtLimited.mjLIMITED_TRUE,
                damping=t["follower_damping"].si,
                solref_limit=[0.002, 1.0],  # stiff tube wall (>= 2 timesteps)
            )
        f.add_site(name=f"{m}_GL_{end}", pos=[0, 0, 0], size=[0.0003, 0, 0])
        for side, sign_v in zip(_sides(m), (1.0, -1.0)):
            name = f"{m}_inner_{end}_{side}"
            anchor = tf.local(sign_a * half + inner[0], sign_v * inner[1], inner[2])
            tube.add_site(name=f"{name}_tube", pos=list(anchor), size=[0.0002, 0, 0])
            rest = (1.0 - t["inner_prestrain"].si) * np.linalg.norm(anchor - tf.local(sign_a * half, 0, 0))
            _add_suspension(b, name, f"{m}_GL_{end}", f"{name}_tube", t["inner_stiffness"].si, rest)


def _add_layered_muscle(b: _Build, m: str) -> None:
    """A bilaminar rectus (LR, MR; SR, IR in the four_recti variant): a pulley tube, and the muscle
    split into GL (through the tube) and OL (on the tube). The OL's share of the maximal force is
    ``layers.ol_force_fraction`` for LR and MR, ``layers.vertical_rectus_ol_fraction`` for SR and IR."""
    origin, pulley, insertion = _muscle_sites(b, m)
    F, l_opt, l_ts, vmax = _strand_constants(b, m)
    frame = pulley_frame(origin, pulley, insertion, vertical=m in VERTICAL_RECTI, nasal=b.nasal)
    b.frames[m] = frame
    tf = _TubeFrame(frame)
    tube = _add_tube_body(b, m, tf)
    _add_transverse_tether(b, m)
    _add_outer_suspensions(b, m, tf, tube)
    _add_followers(b, m, tf, tube)
    _add_side_site(b, f"{m}_side", pulley, insertion)
    gl_path = [
        ("site", f"{m}_origin"),
        ("site", f"{m}_GL_posterior"),
        ("site", f"{m}_GL_anterior"),
        ("geom", "globe", f"{m}_side"),
        ("site", f"{m}_insertion"),
    ]
    ol_fraction = b.p["layers"]["vertical_rectus_ol_fraction" if m in VERTICAL_RECTI else "ol_force_fraction"].si
    rad = b.p.pulleys[m]["radius"].si
    ol_insert = tf.to_world(tf.local(0, 0, rad))
    ol_lopt = np.linalg.norm(ol_insert - origin) / b.p["layers"]["ol_primary_length"].si
    ol_path = [("site", f"{m}_origin"), ("site", f"{m}_pulley")]
    if m not in b.compartmented:
        _add_strand(b, f"{m}_GL", m, "GL", gl_path, (1 - ol_fraction) * F, l_opt, l_ts, vmax)
        _add_strand(b, f"{m}_OL", m, "OL", ol_path, ol_fraction * F, ol_lopt, 0.0, vmax)
        return
    shares = _compartment_shares(b, m)
    for (gl, ol), (compartment, share), site in zip(layer_pairs(m, b.compartmented), shares.items(),
                                                    _add_compartment_insertions(b, m, pulley, insertion)):
        _add_strand(b, gl, m, "GL", gl_path[:-1] + [("site", site)], share * (1 - ol_fraction) * F, l_opt, l_ts,
                    vmax, compartment)
        _add_strand(b, ol, m, "OL", ol_path, share * ol_fraction * F, ol_lopt, 0.0, vmax, compartment)


def _compartment_shares(b: _Build, m: str) -> dict[str, float]:
    """Each compartment's share of a compartmented rectus's force (``[compartments.<M>]``), superior first."""
    if m not in b.p.groups["compartments"]:
        raise ValueError(f"the compartment variant needs a [compartments.{m}] table (superior_fraction, "
                         f"insertion_width) in the parameter file {b.p.origin}; the packaged default has one")
    f = b.p.groups["compartments"][m]["superior_fraction"].si
    return dict(zip(COMPARTMENTS, (f, 1.0 - f)))


def _add_compartment_insertions(b: _Build, m: str, pulley: np.ndarray, insertion: np.ndarray) -> list[str]:
    """The scleral insertion of each compartment of a compartmented rectus: the centre of its half of
    the insertion, a quarter of ``insertion_width`` along the sphere from the muscle's insertion point,
    on the great circle through it perpendicular to the muscle's line of action (the limbus-parallel
    insertion line), superior half first. Returns the site names."""
    r = float(np.linalg.norm(insertion))
    normal = insertion / r
    action = pulley - insertion
    tangent = _unit(action - action.dot(normal) * normal)  # the muscle's pull along the globe
    across = _unit(np.cross(normal, tangent))  # the insertion line
    if across[2] < 0:  # superior first
        across = -across
    theta = 0.25 * b.p.groups["compartments"][m]["insertion_width"].si / r
    names = []
    for compartment, sign in zip(COMPARTMENTS, (1.0, -1.0)):
        point = r * (np.cos(theta) * normal + sign * np.sin(theta) * across)
        name = f"{m}_insertion_{compartment}"
        b.globe.add_site(name=name, pos=list(point), size=[0.0004, 0, 0], rgba=[0.2, 0.2, 0.2, 1])
        names.append(name)
    return names


def _add_layer_coupling(b: _Build, m: str) -> None:
    """Longitudinal visco-elastic coupling between a GL and its pulley tube (off when both are 0).

    The shear between the tube and the GL sliding through it changes the GL's tension anterior
    of the tube by k (L - L0) + c dL/dt, with L the path from the tube's anterior follower round
    the globe to the insertion (L0 at the rest configuration); the reaction acts on the tube. A
    spring tendon along that path is exactly this force. With ``coupling_pulls_only`` the spring
    pulls only while the path is longer than L0 (connective tissue cannot push; the damper acts both
    ways): :func:`_set_coupling_rest_lengths` sets that dead band once L0 is known.
    """
    lay = b.p["layers"]
    k, c = lay["coupling_stiffness"].si, lay["coupling_damping"].si
    if k == 0 and c == 0:
        return
    t = b.spec.add_tendon(name=f"{m}_coupling", width=0.0002, rgba=[0.6, 0.3, 0.6, 0.6], group=3)
    t.wrap_site(f"{m}_GL_anterior")
    t.wrap_geom("globe", f"{m}_side")
    t.wrap_site(f"{m}_insertion")
    t.stiffness = [k, 0.0, 0.0]
    t.springlength = [-1.0, -1.0]  # rest length at qpos0 (primary position, tubes at rest), two-sided
    t.damping = [c, 0.0, 0.0]


def _set_coupling_rest_lengths(spec: mujoco.MjSpec, model: mujoco.MjModel, p: PlantParams, layered) -> bool:
    """For a coupling that pulls only: a dead band from CABLE_FLOOR (not a cable, see there) to the rest
    length the compiler found at qpos0. Returns whether the spec changed (then it is compiled again)."""
    if not p["layers"]["coupling_pulls_only"].value:
        return False
    changed = False
    for m in layered:
        name = f"{m}_coupling"
        if any(model.tendon(i).name == name for i in range(model.ntendon)):
            rest = float(model.tendon_lengthspring[model.tendon(name).id, 0])
            spec.tendon(name).springlength = [CABLE_FLOOR, rest]
            changed = True
    return changed


def _add_tissue_element(b: _Build, name: str, stiffness: np.ndarray, damping: np.ndarray, *, joint: str | None = None,
                        site: str | None = None, refsite: str | None = None) -> None:
    """A linear spring-damper per rotation-vector axis (actuators with zero gain and affine bias),
    on a ball joint (world-referenced) or between two sites (site relative to refsite)."""
    for i, axis in enumerate(TISSUE_AXES):
        if joint is not None:
            gear = [0.0] * 6
            gear[i] = 1.0
            a = b.spec.add_actuator(name=f"{name}_{axis}", target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        else:
            gear = [0.0] * 6
            gear[3 + i] = 1.0  # rotational part of the site transmission
            a = b.spec.add_actuator(name=f"{name}_{axis}", target=site, refsite=refsite, trntype=mujoco.mjtTrn.mjTRN_SITE)
        a.gear = gear
        a.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        a.gainprm = [0.0] * 10
        a.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        bias = [0.0] * 10
        bias[1], bias[2] = -stiffness[i], -damping[i]
        a.biasprm = bias
        a.ctrllimited = False


def _add_orbital_tissue(b: _Build) -> None:
    """Passive globe restraint: one Voigt element per axis, or two in series.

    ``slow_compliance_fraction`` f = 0: a spring-damper (stiffness K, damping B) from the globe
    to the orbit. f > 0: the same static compliance 1/K split into a fast Voigt element
    (stiffness K / (1 - f), damping B) from the globe to an orbital-tissue node, in series with
    a slow one (stiffness K / f, time constant ``slow_time_constant``) from the node to the
    orbit: a two-time-constant plant (Sklavos et al. 2006). The node is a small-inertia body
    on its own ball joint at the globe centre.
    """
    o = b.p["orbital_tissue"]
    K, B, f = o["stiffness"].si, o["damping"].si, o["slow_compliance_fraction"].si
    if f == 0:
        _add_tissue_element(b, "orbital_tissue", K, B, joint="globe")
        return
    node = b.world.add_body(name="orbital_node", pos=[0, 0, 0])
    node.explicitinertial = True
    node.mass = 1e-4  # no translation dof: the mass only keeps the compiler's inertia checks quiet
    node.inertia = [o["node_inertia"].si] * 3
    node.add_joint(name="orbital_node", type=mujoco.mjtJoint.mjJNT_BALL)
    node.add_site(name="orbital_node", pos=[0, 0, 0], size=[0.0002, 0, 0], group=3)
    b.globe.add_site(name="globe_centre", pos=[0, 0, 0], size=[0.0002, 0, 0], group=3)
    k_fast, k_slow = K / (1.0 - f), K / f
    _add_tissue_element(b, "orbital_tissue", k_fast, B, site="globe_centre", refsite="orbital_node")
    _add_tissue_element(b, "orbital_tissue_slow", k_slow, k_slow * o["slow_time_constant"].si, joint="orbital_node")


def _add_cameras(spec: mujoco.MjSpec) -> None:
    """Cameras look at the orbit centre from the temporal side ("lateral", the paper's Fig. 5 view)
    and from front-temporal-above ("oblique")."""
    for cam, eye_pos in (("lateral", [-0.012, -0.085, 0.0]), ("oblique", [0.045, -0.055, 0.04])):
        spec.worldbody.add_camera(name=cam, pos=eye_pos, quat=list(_look_at([-0.012, 0.0, 0.0], eye_pos)))
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    spec.visual.headlight.diffuse = [0.6, 0.6, 0.6]


def _eye_elements(spec: mujoco.MjSpec, p: PlantParams, layered: tuple[str, ...], side: str,
                  compartmented: tuple[str, ...] = ()) -> _Build:
    """One eye's elements, built into ``spec`` at the world origin: the globe, the muscles (bilaminar
    ones on pulley tubes, ``compartmented`` ones with superior and inferior compartments), the layer
    couplings and the orbital tissue. The monocular plant is this eye alone; the binocular plant
    composes two of them (:func:`build_binocular_model`)."""
    b = _Build(spec, p, _add_globe(spec, p), side=side, compartmented=compartmented)
    for m in MUSCLES:
        (_add_layered_muscle if m in layered else _add_fixed_pulley_muscle)(b, m)
    for m in layered:
        _add_layer_coupling(b, m)
    _add_orbital_tissue(b)
    return b


def _check_variant(p: PlantParams, variant: str) -> tuple[str, ...]:
    layered = variant_muscles(variant)
    missing = [m for m in layered if m not in p.groups["pulleys"]]
    if missing:
        raise ValueError(f"variant {variant!r} needs a pulley tube table for {', '.join(missing)} "
                         f"([pulleys.{missing[0]}] in the parameter file {p.origin})")
    return layered


def _check_actuator_order(model: mujoco.MjModel, expected: tuple[str, ...], start: int = 0) -> None:
    names = [model.actuator(i).name for i in range(start, start + len(expected))]
    if names != list(expected):
        raise RuntimeError(f"actuator order {names} differs from {list(expected)}")


def build_plant_model(params: PlantParams | None = None, variant: str = DEFAULT_VARIANT, side: str = "right") -> PlantModel:
    """Build and compile the plant from a validated parameter set (the default file if None).

    ``variant``: ``"horizontal"`` (the default: LR and MR bilaminar on moving pulley tubes, SR and IR
    on fixed pulleys), ``"four_recti"`` (all four recti bilaminar; needs ``[pulleys.SR]`` and
    ``[pulleys.IR]`` in the parameters) or ``"lr_compartments"`` (the default plant with the LR split
    transversely into a superior and an inferior compartment, each with its own GL and OL strand:
    ``LR_GLS, LR_OLS, LR_GLI, LR_OLI``, 10 strands; needs ``[compartments.LR]``). ``side``: ``"right"`` (the default, the parameter file's
    eye) or ``"left"``, its mirror image (:data:`SIDES`)."""
    p = params if params is not None else load_params()
    check_side(side)
    layered = _check_variant(p, variant)
    compartmented = variant_compartments(variant)
    spec = _new_spec(p)
    b = _eye_elements(spec, p, layered, side, compartmented)
    _add_cameras(spec)
    _add_readout_sensors(spec, [s.name for s in b.strands], layered)
    model = spec.compile()
    if _set_coupling_rest_lengths(spec, model, p, layered):
        model = spec.compile()
    # actuators follow creation order: MUSCLES order with GL before OL = strand_names order
    _check_actuator_order(model, strand_names(layered, compartmented))
    return PlantModel(spec, model, p, tuple(b.strands), tuple(b.suspensions), b.frames, variant, layered, side,
                      compartmented)


# ------------------------------------------------------------------------------ two eyes
@dataclass
class BinocularPlantModel:
    """A compiled binocular plant: one MjSpec/MjModel holding both eyes, and each eye's own compiled
    monocular model (``eyes["R"]``, ``eyes["L"]``: the elements before composition, unprefixed), whose
    derived constants (strands, suspensions, pulley frames) the readouts use."""

    spec: mujoco.MjSpec
    model: mujoco.MjModel
    params: PlantParams
    eyes: dict[str, PlantModel]
    eye_position: dict[str, np.ndarray]  # m, head frame: each globe centre
    variant: str = DEFAULT_VARIANT
    layered: tuple[str, ...] = LAYERED_MUSCLES
    compartmented: tuple[str, ...] = ()

    @property
    def strand_names(self) -> tuple[str, ...]:
        return binocular_strand_names(self.layered, self.compartmented)

    def to_xml(self) -> str:
        return self.spec.to_xml()

    def physics_xml(self) -> str:
        """The MJCF without the readout sensors (see :meth:`PlantModel.physics_xml`)."""
        return _SENSOR_BLOCK.sub("", self.to_xml())


def interocular_distance(p: PlantParams) -> float:
    """``head.interocular_distance`` (m), or ValueError when the parameter file has no ``[head]`` table."""
    if "head" not in p.sections:
        raise ValueError(f"the binocular plant needs head.interocular_distance (a [head] table) in the parameter "
                         f"file {p.origin}; the packaged default has one")
    return p["head"]["interocular_distance"].si


def _add_head_cameras(spec: mujoco.MjSpec) -> None:
    """Cameras of the binocular plant: "front" (the face, from ahead and a little above) and "above"."""
    for cam, eye_pos in (("front", [0.16, 0.0, 0.03]), ("above", [0.0, 0.0, 0.16])):
        target = [0.0, 0.0, 0.0]
        if cam == "above":
            spec.worldbody.add_camera(name=cam, pos=eye_pos, quat=[0.7071068, 0.0, 0.0, 0.7071068])
        else:
            spec.worldbody.add_camera(name=cam, pos=eye_pos, quat=list(_look_at(target, eye_pos)))
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    spec.visual.headlight.diffuse = [0.6, 0.6, 0.6]


def build_binocular_model(params: PlantParams | None = None, variant: str = DEFAULT_VARIANT,
                          eye_params: Mapping[str, PlantParams] | None = None) -> BinocularPlantModel:
    """Both eyes in one MuJoCo model, by MjSpec composition.

    Each eye is the monocular plant's spec (:func:`build_plant_model` of ``side="right"`` and of
    ``side="left"``, the mirror image, each compiled on its own first, so its layer couplings' rest
    lengths are set) attached to the head at its globe centre, ``(0, -/+ interocular_distance / 2,
    0)`` (the head frame's origin is midway between the globes; y the subject's left), under the
    prefix ``R_`` or ``L_``: the same builders, so the two eyes differ only by the mirror and the
    position. Cameras are the head's ("front", "above"); the eyes' own cameras are left out.
    ``eye_params``: an eye's own parameters (``{"L": ...}``; an operated eye), the others ``params``."""
    p = params if params is not None else load_params()
    eye_params = dict(eye_params or {})
    layered = _check_variant(p, variant)
    compartmented = variant_compartments(variant)
    ipd = interocular_distance(p)
    head = _new_spec(p)
    head.modelname = "oculomotor_plant_binocular"
    head.stat.extent = 0.12
    head.stat.center = [-0.01, 0.0, 0.0]
    eyes, positions = {}, {}
    for eye in EYES:
        side = EYE_SIDES[eye]
        mono = build_plant_model(eye_params.get(eye, p), variant, side)
        child = mono.spec.copy()  # the eye's compiled spec, less its cameras and light (the head has its own)
        for cam in list(child.cameras):
            child.delete(cam)
        for light in list(child.lights):
            child.delete(light)
        pos = np.array([0.0, -SIDE_NASAL[side] * 0.5 * ipd, 0.0])
        head.attach(child, prefix=f"{eye}_", frame=head.worldbody.add_frame(pos=list(pos)))
        eyes[eye], positions[eye] = mono, pos
    _add_head_cameras(head)
    model = head.compile()
    offset = 0
    for eye in EYES:  # each eye's actuators in its own order: its strands first, then its tissue actuators
        _check_actuator_order(model, tuple(f"{eye}_{n}" for n in strand_names(layered, compartmented)), offset)
        offset += eyes[eye].model.nu
    return BinocularPlantModel(head, model, p, eyes, positions, variant, layered, compartmented)
