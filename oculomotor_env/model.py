"""Build the bilaminar active-pulley eye plant as a MuJoCo model with ``mujoco.MjSpec``.

This is the one place for every geometric and mechanical choice. The mapping of the paper's
elements (Wei, Mutawak & Demer, "Biomechanical modeling of actively controlled rectus
extraocular muscle pulleys") onto MuJoCo:

========================  ======================================================================
Paper                     MuJoCo
========================  ======================================================================
globe                     body ``globe`` with a ball joint at the globe centre (the world origin)
orbital tissue            3 passive actuators on the ball joint (gain 0, affine bias): a linear
                          spring-damper per axis of the rotation vector (torsional x, vertical y,
                          horizontal z)
contractile strand        spatial tendon + MuJoCo ``muscle`` actuator (FL, FV; active force
                          only) + one-sided quadratic tendon spring (the passive element)
GL strand (LR, MR)        annulus -> posterior and anterior via points inside the pulley tube
                          -> wraps the globe (sphere + world-fixed side site) -> scleral insertion
OL strand (LR, MR)        annulus -> OL insertion on the outer wall of the pulley tube
pulley tube               body ``<M>_tube`` on 3 slide joints (tube frame: axial, vertical,
                          outward) at the dataset's pulley point
outer suspensions (4)     tendons from fixed orbital-wall sites to the tube ends, superior and
                          inferior; linear one-sided springs, prestrained so they are taut
inner suspensions (4)     two followers (posterior, anterior) inside the tube carry the GL via
                          points on 2 transverse slide joints each, limited by the tube wall
                          (``clearance``: the GL can never leave the tube) and centred by a
                          superior and an inferior spring tendon each; the GL slides through
                          the via points freely (longitudinal travel)
tendon (GL, SR, IR, SO)   rigid: tendon slack length enters the muscle's length normalisation
activation                MuJoCo muscle activation dynamics (tau_act, tau_deact) or none
========================  ======================================================================

Muscle length mapping: ``lengthrange = [l_ts + 0.5 l_opt, l_ts + 1.5 l_opt]`` with ``range =
[0.5, 1.5]`` makes MuJoCo's L0 equal l_opt and its normalised length ``(L - l_ts) / l_opt``: a
rigid-tendon Hill muscle (shared/notes/ecosystem.md).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from oculomotor_env.params import LAYERED_MUSCLES, MUSCLES, PlantParams, load_params

STRANDS = ("LR_GL", "LR_OL", "MR_GL", "MR_OL", "SR", "IR", "SO", "IO")
"""Contractile strands, in the order used everywhere (innervation, activation, tension)."""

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
SUSPENSIONS = tuple(f"{m}_{k}" for m in LAYERED_MUSCLES for k in SUSPENSION_KINDS)
"""The 16 suspension tendons: 8 per pulley tube (LR, MR)."""

TISSUE_AXES = ("torsional", "vertical", "horizontal")

_INTEGRATORS = {
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
    "rk4": mujoco.mjtIntegrator.mjINT_RK4,
    "euler": mujoco.mjtIntegrator.mjINT_EULER,
}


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

    def to_xml(self) -> str:
        return self.spec.to_xml()


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def pulley_frame(origin: np.ndarray, pulley: np.ndarray, insertion: np.ndarray) -> PulleyFrame:
    """Tube frame: axis = bisector of the GL directions at the pulley, outward = away from x axis.

    The columns (axial, up, outward) are orthonormal; for one tube of the two they form a
    left-handed triple (LR and MR are mirror images), so the body frame uses axial x up.
    """
    axial = _unit(_unit(pulley - origin) + _unit(insertion - pulley))
    radial = pulley - np.array([pulley[0], 0.0, 0.0])  # from the visual axis to the pulley
    outward = _unit(radial - radial.dot(axial) * axial)
    up = np.cross(outward, axial)
    if up[2] < 0:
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


def build_plant_model(params: PlantParams | None = None) -> PlantModel:
    """Build and compile the plant from a validated parameter set (the default file if None)."""
    p = params if params is not None else load_params()
    spec = mujoco.MjSpec()
    spec.modelname = "oculomotor_plant"
    spec.option.timestep = p["simulation"]["timestep"].si
    spec.option.integrator = _INTEGRATORS[p["simulation"]["integrator"].value]
    # Head-fixed eye: the globe rotates about its centre of mass; the tubes' weight (0.2 gf)
    # is negligible beside their suspension forces, so gravity is off.
    spec.option.gravity = [0.0, 0.0, 0.0]
    spec.compiler.autolimits = True
    spec.compiler.saveinertial = True  # the exported XML keeps the explicit masses
    spec.visual.global_.offwidth = 1280
    spec.visual.global_.offheight = 960
    spec.stat.extent = 0.08
    spec.stat.center = [-0.01, 0.0, 0.0]

    radius = p["globe"]["radius"].si
    world = spec.worldbody
    world.add_light(pos=[0.1, 0.0, 0.15], dir=[-0.5, 0.0, -1.0], diffuse=[0.8, 0.8, 0.8])

    # --- globe -----------------------------------------------------------------------------
    globe = world.add_body(name="globe", pos=[0, 0, 0])
    globe.explicitinertial = True
    globe.mass = p["globe"]["mass"].si
    globe.inertia = [p["globe"]["inertia"].si] * 3
    globe.add_joint(name="globe", type=mujoco.mjtJoint.mjJNT_BALL)
    globe.add_geom(
        name="globe",
        type=mujoco.mjtGeom.mjGEOM_SPHERE,
        size=[radius, 0, 0],
        rgba=[0.95, 0.93, 0.88, 1.0],
        contype=0,
        conaffinity=0,
        mass=0,
    )
    # cornea and iris markers show the line of sight (x axis of the globe)
    globe.add_geom(
        name="cornea",
        type=mujoco.mjtGeom.mjGEOM_SPHERE,
        size=[0.2 * radius, 0, 0],
        pos=[0.88 * radius, 0, 0],
        rgba=[0.2, 0.35, 0.6, 1.0],
        contype=0,
        conaffinity=0,
        mass=0,
    )
    globe.add_site(name="gaze", pos=[radius, 0, 0], size=[0.0005, 0, 0])

    timeconst = [p["activation"]["tau_activation"].si, p["activation"]["tau_deactivation"].si]
    dynamics = p["activation"]["dynamics"].value
    curves = p["muscle_curves"]
    ol_fraction = p["layers"]["ol_force_fraction"].si

    strands: list[StrandSpec] = []
    suspensions: list[SuspensionSpec] = []
    frames: dict[str, PulleyFrame] = {}
    colors = {"GL": [0.75, 0.15, 0.15, 1], "OL": [0.95, 0.55, 0.1, 1], "whole": [0.7, 0.2, 0.3, 1]}

    def add_strand(name, muscle, layer, path, max_force, l_opt, l_ts, vmax):
        tendon = spec.add_tendon(name=name, width=0.0007, rgba=colors[layer])
        for kind, *args in path:
            if kind == "site":
                tendon.wrap_site(args[0])
            else:
                tendon.wrap_geom(args[0], args[1])
        e0, e1 = curves["passive_slack"].si, curves["passive_one_force"].si
        slack = l_ts + e0 * l_opt
        k2 = max_force / ((e1 - e0) * l_opt) ** 2
        tendon.stiffness = [0.0, k2, 0.0]  # quadratic one-sided passive element
        tendon.springlength = [0.0, slack]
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
        if dynamics == "linear":
            # da/dt = (u - a) / tau, integrated exactly: the force is affine in innervation
            act.dyntype = mujoco.mjtDyn.mjDYN_FILTEREXACT
            act.dynprm = [timeconst[0]] + [0.0] * 9
        elif dynamics == "none":
            act.dyntype = mujoco.mjtDyn.mjDYN_NONE
        act.actearly = bool(p["activation"]["actearly"].value)
        act.lengthrange = [l_ts + 0.5 * l_opt, l_ts + 1.5 * l_opt]
        act.ctrllimited = True
        act.ctrlrange = [0.0, 1.0]
        strands.append(StrandSpec(name, muscle, layer, max_force, l_opt, l_ts, vmax, slack, k2))

    def side_site(name, a, b):
        """World-fixed side site beside the arc from a to b, so the wrap never flips side."""
        d = _unit(_unit(a) + _unit(b))
        world.add_site(name=name, pos=list(1.6 * radius * d), size=[0.0003, 0, 0], group=3)

    def add_suspension(name, site_a, site_b, stiffness, rest_length):
        t = spec.add_tendon(name=name, width=0.0003, rgba=[0.35, 0.6, 0.35, 1])
        t.wrap_site(site_a)
        t.wrap_site(site_b)
        t.stiffness = [stiffness, 0.0, 0.0]
        t.springlength = [0.0, rest_length]  # pulls only, above its rest length
        suspensions.append(SuspensionSpec(name, stiffness, rest_length))

    layered = {m: None for m in LAYERED_MUSCLES}
    for m in MUSCLES:
        q = p.muscles[m]
        origin, pulley, insertion = q["origin"].si, q["pulley"].si, q["insertion"].si
        F, l_opt, l_ts = q["max_force"].si, q["optimal_length"].si, q["tendon_slack"].si
        vmax = q["vmax"].si * curves["vmax_scale"].si
        world.add_site(name=f"{m}_origin", pos=list(origin), size=[0.0004, 0, 0])
        globe.add_site(name=f"{m}_insertion", pos=list(insertion), size=[0.0005, 0, 0], rgba=[0.2, 0.2, 0.2, 1])
        if m not in layered:
            world.add_site(name=f"{m}_pulley", pos=list(pulley), size=[0.0006, 0, 0], rgba=[0.2, 0.5, 0.2, 1])
            side_site(f"{m}_side", pulley, insertion)
            path = [("site", f"{m}_origin"), ("site", f"{m}_pulley"), ("geom", "globe", f"{m}_side"), ("site", f"{m}_insertion")]
            add_strand(m, m, "whole", path, F, l_opt, l_ts, vmax)
            continue

        # --- pulley tube of a horizontal rectus ----------------------------------------------
        t = p.pulleys[m]
        frame = pulley_frame(origin, pulley, insertion)
        frames[m] = frame
        axial, up, outward = frame.axes.T
        R = np.column_stack([axial, up, np.cross(axial, up)])  # body frame (right-handed)
        w_sign = float(np.sign(np.dot(R[:, 2], outward)))  # body z = w_sign * outward

        def local(a, v, w):
            """Tube-frame (axial, up, outward) coordinates -> tube-body coordinates."""
            return np.array([a, v, w_sign * w])

        half, rad, clear = 0.5 * t["length"].si, t["radius"].si, t["clearance"].si
        tube = world.add_body(name=f"{m}_tube", pos=list(pulley), quat=list(_mat2quat(R)))
        tube.explicitinertial = True
        tube.mass = t["mass"].si
        tube.inertia = [1e-10] * 3
        for axis_name, axis in zip(("axial", "vertical", "outward"), (local(1, 0, 0), local(0, 1, 0), local(0, 0, 1))):
            tube.add_joint(
                name=f"{m}_tube_{axis_name}",
                type=mujoco.mjtJoint.mjJNT_SLIDE,
                axis=list(axis),
                damping=t["damping"].si,
            )
        tube.add_geom(
            name=f"{m}_tube",
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            fromto=[-half, 0, 0, half, 0, 0],
            size=[rad, 0, 0],
            rgba=[0.3, 0.7, 0.4, 0.35],
            contype=0,
            conaffinity=0,
            mass=0,
        )
        tube.add_site(name=f"{m}_pulley", pos=list(local(0, 0, rad)), size=[0.0006, 0, 0], rgba=[0.1, 0.5, 0.1, 1])

        def local_to_world(v):
            return pulley + R @ np.asarray(v)

        # outer suspensions: tube wall at each end, superior and inferior, to orbital-wall origins
        for end, sign_a in (("anterior", 1.0), ("posterior", -1.0)):
            offset = t[f"outer_{end}_offset"].si
            k = t[f"outer_{end}_stiffness"].si
            for side, sign_v in (("superior", 1.0), ("inferior", -1.0)):
                attach = local(sign_a * half, sign_v * rad, 0.0)
                wall = attach + local(offset[0], sign_v * offset[1], offset[2])
                name = f"{m}_outer_{end}_{side}"
                tube.add_site(name=f"{name}_tube", pos=list(attach), size=[0.0003, 0, 0])
                world.add_site(name=f"{name}_wall", pos=list(local_to_world(wall)), size=[0.0004, 0, 0], rgba=[0.4, 0.4, 0.4, 1])
                rest = (1.0 - t["outer_prestrain"].si) * np.linalg.norm(wall - attach)
                add_suspension(name, f"{name}_wall", f"{name}_tube", k, rest)

        # followers: GL via points on transverse slides, limited by the tube wall
        inner = t["inner_offset"].si
        for end, sign_a in (("posterior", -1.0), ("anterior", 1.0)):
            f = tube.add_body(name=f"{m}_follower_{end}", pos=[sign_a * half, 0, 0])
            f.explicitinertial = True
            f.mass = t["follower_mass"].si
            f.inertia = [1e-11] * 3
            for axis_name, axis in (("vertical", local(0, 1, 0)), ("outward", local(0, 0, 1))):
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
            for side, sign_v in (("superior", 1.0), ("inferior", -1.0)):
                name = f"{m}_inner_{end}_{side}"
                anchor = local(sign_a * half + inner[0], sign_v * inner[1], inner[2])
                tube.add_site(name=f"{name}_tube", pos=list(anchor), size=[0.0002, 0, 0])
                rest = (1.0 - t["inner_prestrain"].si) * np.linalg.norm(anchor - local(sign_a * half, 0, 0))
                add_suspension(name, f"{m}_GL_{end}", f"{name}_tube", t["inner_stiffness"].si, rest)

        side_site(f"{m}_side", pulley, insertion)
        gl_path = [
            ("site", f"{m}_origin"),
            ("site", f"{m}_GL_posterior"),
            ("site", f"{m}_GL_anterior"),
            ("geom", "globe", f"{m}_side"),
            ("site", f"{m}_insertion"),
        ]
        add_strand(f"{m}_GL", m, "GL", gl_path, (1 - ol_fraction) * F, l_opt, l_ts, vmax)
        ol_insert = local_to_world(local(0, 0, rad))
        ol_lopt = np.linalg.norm(ol_insert - origin) / p["layers"]["ol_primary_length"].si
        add_strand(f"{m}_OL", m, "OL", [("site", f"{m}_origin"), ("site", f"{m}_pulley")], ol_fraction * F, ol_lopt, 0.0, vmax)

    # orbital tissue: a spring-damper per rotation-vector axis (actuators with zero gain)
    K, B = p["orbital_tissue"]["stiffness"].si, p["orbital_tissue"]["damping"].si
    for i, axis in enumerate(TISSUE_AXES):
        gear = [0.0] * 6
        gear[i] = 1.0
        a = spec.add_actuator(name=f"orbital_tissue_{axis}", target="globe", trntype=mujoco.mjtTrn.mjTRN_JOINT)
        a.gear = gear
        a.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        a.gainprm = [0.0] * 10
        a.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        bias = [0.0] * 10
        bias[1], bias[2] = -K[i], -B[i]
        a.biasprm = bias
        a.ctrllimited = False

    # cameras look at the orbit centre from the temporal side ("lateral", the paper's Fig. 5 view)
    # and from front-temporal-above ("oblique")
    for cam, eye_pos in (("lateral", [-0.012, -0.085, 0.0]), ("oblique", [0.045, -0.055, 0.04])):
        world.add_camera(name=cam, pos=eye_pos, quat=list(_look_at([-0.012, 0.0, 0.0], eye_pos)))
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    spec.visual.headlight.diffuse = [0.6, 0.6, 0.6]

    model = spec.compile()
    # actuators follow creation order: MUSCLES order with GL before OL = STRANDS order
    names = [model.actuator(i).name for i in range(8)]
    if names != list(STRANDS):
        raise RuntimeError(f"actuator order {names} differs from {STRANDS}")
    return PlantModel(spec, model, p, tuple(strands), tuple(suspensions), frames)
