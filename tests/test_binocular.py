"""The binocular plant: both eyes in one MuJoCo model, the left the mirror image of the right.

The monocular plant must not change with it: its model is compared, XML for XML, with the one the
package built before the binocular plant was added (tests/data/plant_monocular_*.xml, written by
MuJoCo 4.2.0 from ``build_plant_model(variant=...).to_xml()``)."""

from pathlib import Path

import numpy as np
import pytest

from oculomotor_env import model as M
from oculomotor_env.binocular import BinocularPlant, eye_target_deg
from oculomotor_env.params import ParameterError, default_params_path, load_params
from oculomotor_env.plant import Plant

DATA = Path(__file__).parent / "data"
V010 = default_params_path().parent / "plant_v0_1_0.toml"


@pytest.fixture(scope="module")
def plant():
    return BinocularPlant()


# ------------------------------------------------------------------ the monocular plant is unchanged
@pytest.mark.parametrize("variant", ["horizontal", "four_recti"])
def test_monocular_model_is_the_one_before_the_binocular_plant(variant):
    golden = (DATA / f"plant_monocular_{variant}.xml").read_text()
    assert M.build_plant_model(variant=variant).to_xml() == golden


def test_monocular_start_state_key_is_the_shipped_one():
    """The shipped settled states are keyed by the monocular model's hash: it still finds them."""
    from importlib import resources

    from oculomotor_env.envs.start_states import model_key

    shipped = Path(str(resources.files("oculomotor_env").joinpath("data")))
    assert (shipped / f"fixation_states_{model_key(Plant())}.npz").exists()


# ------------------------------------------------------------------ composition and names
def test_strand_names_are_all_of_r_then_all_of_l(plant):
    assert plant.strand_names == M.BINOCULAR_STRANDS
    assert M.BINOCULAR_STRANDS == tuple(f"R_{n}" for n in M.STRANDS) + tuple(f"L_{n}" for n in M.STRANDS)
    m = plant.model
    for eye in M.EYES:  # each eye's actuators are its strands, in its plant's order
        v = plant.eye[eye]
        assert [m.actuator(i).name for i in range(v.actuators.start, v.actuators.stop)] == [f"{eye}_{n}" for n in M.STRANDS]
    four = BinocularPlant(variant="four_recti")
    assert len(four.strand_names) == 20 and four.strand_names[:10] == tuple(f"R_{n}" for n in M.strand_names(M.VARIANTS["four_recti"]))


def test_each_eye_is_the_monocular_plant_composed(plant):
    """Each eye has the monocular plant's elements under its prefix; the globes sit at -/+ half the
    interocular distance from the head's origin."""
    m, mono = plant.model, M.build_plant_model()
    ipd = load_params()["head"]["interocular_distance"].value
    for eye, side in (("R", -1.0), ("L", 1.0)):
        assert plant.eye_position_mm[M.EYES.index(eye)] == pytest.approx([0.0, side * ipd / 2, 0.0])
        for kind, n in (("tendon", mono.model.ntendon), ("site", mono.model.nsite), ("jnt", mono.model.njnt)):
            names = [getattr(m, kind if kind != "jnt" else "joint")(i).name for i in range(getattr(m, f"n{kind}"))]
            assert sum(x.startswith(f"{eye}_") for x in names) == n, (eye, kind)
    assert m.nu == 2 * mono.model.nu and m.nq == 2 * mono.model.nq


def test_left_geometry_mirrors_the_right(plant):
    """Every site of the left eye is its right-eye twin reflected across the mid-sagittal plane (y -> -y)."""
    m, d = plant.model, plant.data
    plant.reset()
    names = [m.site(i).name for i in range(m.nsite) if m.site(i).name.startswith("R_")]
    r = np.array([d.site_xpos[m.site(n).id] for n in names])
    left = np.array([d.site_xpos[m.site("L_" + n[2:]).id] for n in names])
    np.testing.assert_allclose(left, r * [1.0, -1.0, 1.0], atol=1e-12)
    # the nasal suspensions of the vertical recti's tubes (four_recti) sit on the nasal side of each eye
    four = BinocularPlant(variant="four_recti")
    for eye, nasal in (("R", 1.0), ("L", -1.0)):
        s = four.model.site(f"{eye}_SR_outer_anterior_nasal_wall").id
        t = four.model.site(f"{eye}_SR_outer_anterior_temporal_wall").id
        assert nasal * (four.data.site_xpos[s, 1] - four.data.site_xpos[t, 1]) > 0


def test_interocular_distance_is_a_sourced_parameter():
    q = load_params()["head"]["interocular_distance"]
    assert q.unit == "mm" and "Dodgson 2004" in q.source and 45 <= q.value <= 80
    with pytest.raises(ParameterError, match=r"head.interocular_distance = 30.0 is invalid; allowed: \[45, 80\] mm"):
        load_params(overrides={"head.interocular_distance": 30.0})
    assert "head" not in load_params(V010).sections  # an older file without [head]: the monocular plant builds
    with pytest.raises(ValueError, match=r"needs head.interocular_distance"):
        BinocularPlant(V010)
    wide = BinocularPlant(overrides={"head.interocular_distance": 70.0})
    assert wide.eye_position_mm[:, 1] == pytest.approx([-35.0, 35.0])


# ------------------------------------------------------------------ dynamics
def test_mirrored_innervation_gives_mirrored_gaze(plant):
    """R abducting with R_LR equals L abducting with L_LR: vertical angles equal, horizontal and
    torsional ones opposite; the same with an oblique mix of all strands."""
    rng = np.random.default_rng(3)
    for u_eye in (np.array([0.6, 0.65, 0.05, 0.1, 0.1, 0.1, 0.1, 0.1]), rng.uniform(0, 0.6, 8)):
        plant.reset()
        plant.set_innervation(np.concatenate([u_eye, u_eye]))
        plant.step(150)
        r, left = plant.fick_deg
        assert abs(r[0]) > 1.0  # it moved
        np.testing.assert_allclose(left, r * [-1.0, 1.0, -1.0], atol=1e-9)
        np.testing.assert_allclose(plant.tension_g[8:], plant.tension_g[:8], rtol=1e-9, atol=1e-9)
    plant.reset()
    plant.set_innervation({"R_LR_GL": 0.6, "R_LR_OL": 0.65, "L_LR_GL": 0.6, "L_LR_OL": 0.65})
    plant.step(200)
    assert plant.fick_deg[0, 0] > 10 and plant.fick_deg[1, 0] < -10 and plant.vergence_deg < -20  # both abduct: divergence


def test_each_eye_moves_like_the_monocular_plant(plant):
    """The composed eyes step like the monocular plant of their side (right, and the mirrored left)."""
    u = np.random.default_rng(5).uniform(0, 0.5, 16)
    plant.reset()
    plant.set_innervation(u)
    plant.step(100)
    for k, side in enumerate(("right", "left")):
        mono = Plant(side=side)
        mono.set_innervation(u[8 * k : 8 * k + 8])
        mono.step(100)
        np.testing.assert_allclose(plant.fick_deg[k], mono.fick_deg, atol=1e-3)
        np.testing.assert_allclose(plant.eye[M.EYES[k]].tension_g, mono.tension_g, rtol=1e-4, atol=1e-3)
        np.testing.assert_allclose(plant.eye[M.EYES[k]].pulley_shift_mm, mono.pulley_shift_mm, atol=1e-5)


def test_passive_rest_is_near_primary_in_both_eyes(plant):
    plant.reset()
    plant.step(1000)  # 1 s with no innervation
    f = plant.fick_deg
    assert np.all(np.abs(f[:, :2]) < 3.0), f
    assert np.all(plant.eye_speed_deg_s < 1.0)


def test_reset_places_each_eye_and_rejects_bad_input(plant):
    plant.reset(gaze_deg=[[10.0, 5.0], [-4.0, 5.0]])
    np.testing.assert_allclose(plant.fick_deg[:, :2], [[10.0, 5.0], [-4.0, 5.0]], atol=1e-9)
    assert plant.vergence_deg == pytest.approx(-14.0)
    np.testing.assert_allclose(plant.torsion_deg, 0.0, atol=1e-9)
    with pytest.raises(ValueError, match="within \\+/-60 deg"):
        plant.reset(gaze_deg=[70.0, 0.0])
    plant.reset(torsion_deg=[2.0, -3.0])
    np.testing.assert_allclose(plant.torsion_deg, [2.0, -3.0], atol=1e-9)
    with pytest.raises(ValueError, match="torsion_deg must be one number or one per eye"):
        plant.reset(torsion_deg=[1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match=r"side = 'centre'; allowed: 'right', 'left'"):
        Plant(side="centre")
    with pytest.raises(ValueError, match=r"shape \(16,\)"):
        plant.set_innervation(np.zeros(8))
    with pytest.raises(ValueError, match="unknown strand name"):
        plant.set_innervation({"LR_GL": 0.5})


def test_eye_target_points_each_eye_at_the_point(plant):
    """A point straight ahead at distance D asks each eye to turn nasally by atan(ipd / 2 / D)."""
    ipd = plant.eye_position_mm[1, 1] - plant.eye_position_mm[0, 1]
    g = plant.target_gaze_deg([500.0, 0.0, 0.0])
    half = np.degrees(np.arctan(ipd / 2 / 500.0))
    np.testing.assert_allclose(g, [[-half, 0.0], [half, 0.0]], atol=1e-12)
    with pytest.raises(ValueError, match="ahead of the eye"):
        eye_target_deg([-10.0, 0.0, 0.0], [0.0, 31.5, 0.0])


# ------------------------------------------------------------------ the QP on both eyes
def test_qp_saccade_and_vergence_reach_a_near_target_in_both_eyes():
    """From fixation of a far point straight ahead to a near point up and to the left: each eye's
    QP (its own target direction) brings its eye within 1 deg of it; the vergence follows."""
    from agents.qp_binocular import BinocularQP

    plant = BinocularPlant()
    qp = BinocularQP(plant, control_interval=0.005, horizon=0.005, linearization="linear")
    far, near = [2000.0, 0.0, 0.0], [300.0, 60.0, 40.0]  # mm, head frame
    plant.reset(gaze_deg=plant.target_gaze_deg(far))
    qp.fixate_point(far)
    for _ in range(30):
        qp.step()
    start = plant.fick_deg[:, :2].copy()
    qp.saccade_to_point(near)
    for _ in range(80):  # 0.4 s
        qp.step()
    target = plant.target_gaze_deg(near)
    moved = np.linalg.norm(target - start, axis=1)
    assert np.all(moved > 8.0) and abs(target[0, 0] - target[1, 0]) > 10.0  # a saccade and a vergence change
    for k, e in enumerate(("R", "L")):
        d = np.asarray(plant.gaze_direction[k])
        t = np.asarray(plant.eye[e].position_mm)
        want = (np.asarray(near) - t) / np.linalg.norm(np.asarray(near) - t)
        err = np.degrees(np.arccos(min(1.0, float(d @ want))))
        assert err < 1.0, (e, err, plant.fick_deg)
    assert plant.vergence_deg == pytest.approx(target[1, 0] - target[0, 0], abs=1.0)
    assert all(info["status"] == "optimal" for info in qp.last_info.values())


def test_an_eye_state_round_trips_through_its_monocular_plant(plant):
    rng = np.random.default_rng(9)
    plant.reset(gaze_deg=[[8.0, -3.0], [2.0, 4.0]])
    plant.set_innervation(rng.uniform(0, 0.4, 16))
    plant.step(20)
    mono = {e: Plant(side=s) for e, s in (("R", "right"), ("L", "left"))}
    for e in ("R", "L"):
        plant.eye[e].copy_to(mono[e])
        np.testing.assert_allclose(mono[e].fick_deg, plant.eye[e].fick_deg, atol=1e-12)
        np.testing.assert_allclose(mono[e].tension_g, plant.eye[e].tension_g, rtol=1e-6, atol=1e-6)
    before = plant.fick_deg.copy()
    states = {e: mono[e].get_state() for e in ("R", "L")}
    plant.reset()
    plant.set_eye_states(states, mono)
    np.testing.assert_allclose(plant.fick_deg, before, atol=1e-12)


def test_the_kept_0_4_parameter_file_is_the_default_plant():
    """plant_v0_4_0.toml (kept byte for byte, so records that hash it still name it) compiles to the
    default monocular model: the packaged default differs from it only by the binocular [head] table and the
    compartment variant's [compartments.LR]."""
    from oculomotor_env.model import build_plant_model
    from oculomotor_env.params import default_params_path

    kept = default_params_path().parent / "plant_v0_4_0.toml"
    assert "head" not in load_params(kept).sections and "head" in load_params().sections
    assert build_plant_model(load_params(kept)).physics_xml() == build_plant_model(load_params()).physics_xml()
