"""The load-sharing diagnosis: its measurements respond to the mechanics they name."""

import numpy as np
import pytest

from agents.qp import QPController
from oculomotor_env.analysis.plant import load_sharing as ls
from oculomotor_env.plant import Plant


@pytest.fixture(scope="module")
def plant():
    return Plant()


def test_unit_torque_has_each_muscles_sign_and_the_orbital_layers_none(plant):
    plant.reset()
    g = ls.unit_torque_gmm(plant)
    names = plant.strand_names
    assert g[names.index("LR_GL"), 2] < -100  # abducts (+z is adduction)
    assert g[names.index("MR_GL"), 2] > 100
    assert g[names.index("SR"), 1] < -100 and g[names.index("IR"), 1] > 100  # SR elevates, IR depresses
    for n in ("LR_OL", "MR_OL"):
        assert np.allclose(g[names.index(n)], 0.0)  # an OL pulls its tube, not the globe


def test_unit_torque_follows_the_active_force_length_curve(plant):
    """The torque per unit innervation is the moment arm times F0 x FL: moving the eye into the MR's
    field shortens it and lowers its FL, so its torque per unit innervation falls, and more so on a
    narrower ascending limb (UPAT's fl_min 0.55)."""
    names = plant.strand_names
    narrow = Plant(overrides={"muscle_curves.fl_min": 0.55})
    ratio = {}
    for name, p in (("packaged", plant), ("narrow", narrow)):
        values = []
        for h in (0.0, -30.0):
            p.reset(gaze_deg=(h, 0.0))
            values.append(ls.unit_torque_gmm(p)[names.index("MR_GL"), 2])
        ratio[name] = values[1] / values[0]
    assert ratio["narrow"] < ratio["packaged"] < 0.95


@pytest.mark.parametrize("position, antagonist", [(30.0, "MR_GL"), (-30.0, "LR_GL")])
def test_the_antagonist_is_silent_because_its_bound_multiplier_is_positive(plant, position, antagonist):
    """At 30 deg the static min-||A||^2 problem reproduces the QP's sharing, and the antagonist's GL sits
    on its lower bound with a positive multiplier: the paper's cost never innervates it."""
    ctrl = QPController(plant)
    ls._settle(plant, ctrl, (position, 0.0))
    st = ls.static_sharing(plant, ctrl)
    assert st["solver_success"]
    assert st["static_innervation"][antagonist] < 1e-6
    assert st["bound_multiplier"][antagonist] > 0.5
    qp, static = st["qp_innervation"], st["static_innervation"]
    assert max(abs(qp[n] - static[n]) for n in plant.strand_names) < 0.3  # the static problem explains the QP's choice


def test_the_coupling_diagnosis_sees_the_coupling_and_its_absence():
    on = ls.coupling_diagnosis(Plant(), QPController(Plant()))
    p = Plant(overrides={"layers.coupling_stiffness": 0.0, "layers.coupling_damping": 0.0})
    off = ls.coupling_diagnosis(p, QPController(p))
    for mu in ("LR", "MR"):
        assert on[mu]["gl_innervation"] < 1e-3  # 30 deg OFF: the GL is not innervated
        assert on[mu]["coupling_g"] > 1.0 and abs(off[mu]["coupling_g"]) < 0.05
        assert on[mu]["gl_slide_mm"] > 1.0  # the eye turned away: the GL slid anteriorly through its tube
    assert all(v > 0 for v in on["tube_ap_stiffness_gf_per_mm"].values())
    # the coupling stiffens the tube along its axis
    assert all(on["tube_ap_stiffness_gf_per_mm"][m] > off["tube_ap_stiffness_gf_per_mm"][m] for m in ("LR", "MR"))


def test_passive_diagnosis_is_the_quadratic_element_of_the_parameters():
    p = Plant()
    d = ls.passive_diagnosis(p)
    for mu in ("LR", "MR"):
        rows = d[mu]["positions"]
        field, off = ("+30", "-30") if mu == "LR" else ("-30", "+30")
        assert rows[off]["passive_g"] > rows["+0"]["passive_g"] > rows[field]["passive_g"] >= 0.0
        # F = k2 x^2: the stiffness at a force F is 2 F / x
        x = rows[off]["length_mm"] - d[mu]["slack_mm"]
        assert rows[off]["stiffness_g_per_mm"] == pytest.approx(2 * rows[off]["passive_g"] / x, rel=1e-6)
    # a later passive slack (a longer slack length) lowers every passive force
    q = Plant(overrides={"muscle_curves.passive_slack": 0.9})
    assert ls.passive_diagnosis(q)["MR"]["positions"]["+30"]["passive_g"] < d["MR"]["positions"]["+30"]["passive_g"]


def test_force_capacity_reports_reach_and_falling_capacity_into_the_field(plant):
    ctrl = QPController(plant)
    cap = ls.force_capacity(plant, ctrl, capacity_deg=(0.0, 30.0), extreme_deg=(45.0,))
    for mu in ("LR", "MR"):
        c = cap[mu]["capacity"]
        assert c[1]["L_over_L0"] < c[0]["L_over_L0"]  # into the field the GL shortens
        assert c[1]["max_active_g"] < c[0]["max_active_g"]
        e = cap[mu]["extreme"][0]
        assert 0 < e["reached_deg"] <= 46.0 and e["agonist_g"] > 0


@pytest.mark.slow
def test_cli_writes_the_report(tmp_path, capsys):
    """End to end (about 7 s): the command writes the report; the measures themselves are tested above."""
    from oculomotor_env.cli import main

    assert main(["load-sharing", "--out", str(tmp_path), "--variant", "horizontal", "--family", "1", "--quiet"]) == 0
    text = (tmp_path / "report.md").read_text()
    assert "static sharing problem" in text and "Plant `horizontal`" in text
    assert "The antagonist across a family of plants" in text
    assert "insertional force at 30 deg" in capsys.readouterr().out


def test_family_overrides_span_the_axes_and_scale_the_file_values():
    from oculomotor_env.analysis.plant.calibrate import FREE_PARAMETERS
    from oculomotor_env.params import load_params

    base = load_params()
    k = len(FREE_PARAMETERS) + len(ls.FAMILY_AXES)
    lo, hi = ls.family_overrides(np.zeros(k)), ls.family_overrides(np.ones(k))
    assert lo["layers.coupling_stiffness"] == 0.0 and hi["layers.coupling_stiffness"] == 10.0
    assert lo["layers.ol_force_fraction"] == 0.3 and hi["layers.ol_force_fraction"] == pytest.approx(0.6)
    k0 = base.get("pulleys.LR.outer_anterior_stiffness").value
    assert lo["pulleys.LR.outer_anterior_stiffness"] == pytest.approx(0.5 * k0)
    assert hi["orbital_tissue.stiffness"] == pytest.approx([2.0 * x for x in base.get("orbital_tissue.stiffness").value])


def test_on_plants_across_the_family_the_antagonist_stays_silent():
    """The report's claim, on two members (a short sweep): the stretched antagonist's GL is not innervated
    30 deg OFF and its bound multiplier is positive; the members are different plants (their OFF forces
    differ); a sweep without the OFF positions is refused."""
    fam = ls.antagonist_across_plants(2, seed=1, sweep=(-30.0, 0.0, 30.0))
    rows = [r for r in fam["rows"] if not r["diverged"]]
    assert len(rows) == 2
    for r in rows:
        for mu in ("LR", "MR"):
            assert r[mu]["gl_innervation"] < 1e-3 and r[mu]["ol_innervation"] >= 0.05 - 1e-6
            assert r[mu]["gl_bound_multiplier"] > 0.0
            assert 0.0 < r[mu]["insertion_off_g"] < 100.0
        assert 0.0 <= r["fig4_ol_above_gl_fraction"] <= 1.0  # the saccade's main course was found and measured
    assert rows[0]["LR"]["insertion_off_g"] != rows[1]["LR"]["insertion_off_g"]
    assert fam["summary"]["members_with_both_layers_active"] == 0
    with pytest.raises(ValueError, match="-30 and \\+30"):
        ls.antagonist_across_plants(1, sweep=(0.0, 30.0))
