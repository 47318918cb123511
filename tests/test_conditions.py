"""Clinical conditions and surgeries (oculomotor_env.conditions): the data file and its loader, what each
condition changes (and nothing else), the binocular plant's and the envs' option, and the Hess chart."""

import math
from pathlib import Path

import numpy as np
import pytest

from oculomotor_env.conditions import (Condition, Surgery, load_conditions, resolve_conditions, surgery_overrides)
from oculomotor_env.params import STATUSES, ParameterError, load_params
from oculomotor_env.plant import Plant

ROOT = Path(__file__).resolve().parents[1]


def test_the_packaged_file_loads_with_every_value_sourced():
    named = load_conditions()
    assert {"abducens_palsy_complete", "abducens_palsy_partial", "trochlear_palsy", "oculomotor_palsy",
            "mr_recession_6mm", "lr_resection_6mm"} <= set(named)
    for c in named.values():
        assert c.status in STATUSES and c.source.strip() and c.description.strip()
    assert named["oculomotor_palsy"].muscles == ("MR", "SR", "IR", "IO")
    assert named["abducens_palsy_complete"].force_gain == 0.0


@pytest.mark.parametrize("text, fault", [
    ("[bogus]\n", "unknown section(s) ['bogus']"),
    ("[conditions.x]\nmuscles = ['LR']\n", "missing field(s) ['description', 'force_gain']"),
    ("[conditions.x]\ndescription = 'd'\nmuscles = ['LR']\nforce_gain = 0.5\n", "expected a table {value, unit, status, source}"),
    ("[conditions.x]\ndescription = 'd'\nmuscles = ['LR']\n"
     "force_gain = { value = 0.5, unit = '%', status = 'estimate', source = 's' }\n", "unit must be '1'"),
    ("[conditions.x]\ndescription = 'd'\nmuscles = ['LR']\n"
     "force_gain = { value = 0.5, unit = '1', status = 'guess', source = 's' }\n", "status must be one of"),
    ("[conditions.x]\ndescription = 'd'\nmuscles = ['LR']\n"
     "force_gain = { value = 1.5, unit = '1', status = 'estimate', source = 's' }\n", "force_gain = 1.5; allowed: a number in [0, 1]"),
    ("[conditions.x]\ndescription = 'd'\nmuscles = ['XR']\n"
     "force_gain = { value = 0.5, unit = '1', status = 'estimate', source = 's' }\n", "muscles = ['XR']"),
    ("[surgeries.y]\ndescription = 'd'\nprocedure = 'transposition'\nmuscle = 'MR'\n"
     "amount = { value = 5.0, unit = 'mm', status = 'estimate', source = 's' }\n", "procedure = 'transposition'"),
    ("[surgeries.y]\ndescription = 'd'\nprocedure = 'recession'\nmuscle = 'MR'\n"
     "amount = { value = 50.0, unit = 'mm', status = 'estimate', source = 's' }\n", "amount_mm = 50.0; allowed: (0, 15] mm"),
    ("[meta]\nwhat = 'nothing'\n", "no [conditions.*] or [surgeries.*] entry"),
    ("[conditions\n", "not valid TOML"),
])
def test_the_loader_refuses_a_bad_file_naming_the_fault(tmp_path, text, fault):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(ParameterError) as e:
        load_conditions(f)
    assert str(e.value).startswith(str(f)) and fault in str(e.value), str(e.value)


def test_an_unknown_name_lists_the_allowed_ones():
    with pytest.raises(ValueError, match="not a named condition or surgery; allowed: \\['abducens_palsy_complete'"):
        resolve_conditions("lr_palsy")
    with pytest.raises(ValueError, match="need a name, a Condition, a Surgery"):
        resolve_conditions({"R": "trochlear_palsy"})


def test_a_palsy_scales_its_muscles_active_force_and_changes_nothing_else():
    healthy, palsied = Plant(), Plant(condition="oculomotor_palsy")
    gain_h, gain_p = healthy.model.actuator_gainprm, palsied.model.actuator_gainprm
    for i, name in enumerate(healthy.strand_names):
        expect = 0.0 if name.split("_")[0] in ("MR", "SR", "IR", "IO") else gain_h[i, 2]
        assert gain_p[i, 2] == expect, name
    changed = np.zeros_like(gain_h, dtype=bool)
    changed[: healthy.n_strands, 2] = True
    assert np.array_equal(gain_h[~changed], gain_p[~changed])
    # the rest of the model: the same XML once the scaled forces are put back
    xml_h, xml_p = healthy.plant_model.physics_xml().splitlines(), palsied.plant_model.physics_xml().splitlines()
    diff = [a.strip().split('"')[1] for a, b in zip(xml_h, xml_p) if a != b]
    assert len(xml_h) == len(xml_p) and diff == ["MR_GL", "MR_OL", "SR", "IR", "IO"]  # their actuators' lines only
    # passive properties stay
    assert np.array_equal(healthy._passive_k2, palsied._passive_k2) and np.array_equal(healthy._damping_gf, palsied._damping_gf)


def test_a_palsy_keys_its_own_start_states():
    from oculomotor_env.envs.start_states import model_key

    assert model_key(Plant()) != model_key(Plant(condition="abducens_palsy_partial"))
    assert model_key(Plant()) == model_key(Plant(condition=[]))


def test_a_recession_moves_the_insertion_back_by_its_arc_on_the_globe():
    p = load_params()
    old = np.array(p.muscles["MR"]["insertion"].value)
    new = np.array(surgery_overrides(p, [Surgery("r", "recession", "MR", 6.0)])["muscles.MR.insertion"])
    r = np.linalg.norm(old)
    assert np.linalg.norm(new) == pytest.approx(r)
    arc = r * math.acos(np.dot(old, new) / r**2)
    assert arc == pytest.approx(6.0, rel=1e-9)
    assert new[0] < old[0] and new[2] == pytest.approx(old[2], abs=1e-12)  # backwards, in its plane (z = 0)
    plant = Plant(condition="mr_recession_6mm")
    assert plant.params.muscles["MR"]["insertion"].value == pytest.approx(new.tolist())
    assert plant.params.muscles["LR"]["insertion"].value == p.muscles["LR"]["insertion"].value


def test_a_resection_shortens_the_tendon_and_refuses_more_than_it_has():
    p = load_params()
    slack = p.muscles["LR"]["tendon_slack"].value
    o = surgery_overrides(p, [Surgery("s", "resection", "LR", 6.0)])
    assert o == {"muscles.LR.tendon_slack": pytest.approx(slack - 6.0)}
    with pytest.raises(ValueError, match="leaves no tendon"):
        surgery_overrides(p, [Surgery("s", "resection", "LR", slack if slack <= 15 else 15.0)])


def test_a_held_innervation_moves_a_palsied_or_operated_eye_as_expected():
    """With the same innervation (LR on, the rest low), a complete LR palsy stays near primary, a weakened
    MR (recession) lets the eye abduct further than the healthy one."""
    u = [0.5, 0.5, 0.0, 0.0, 0.1, 0.1, 0.1, 0.1]
    out = {}
    for name in (None, "abducens_palsy_complete", "mr_recession_6mm"):
        pl = Plant(condition=name)
        pl.reset()
        pl.set_innervation(u)
        pl.step(1000)
        out[name] = pl.fick_deg[0]
    assert out[None] > 20.0 and abs(out["abducens_palsy_complete"]) < 3.0 and out["mr_recession_6mm"] > out[None] + 2.0


def test_the_binocular_plant_takes_a_condition_per_eye():
    from oculomotor_env.binocular import BinocularPlant

    b = BinocularPlant(condition={"L": ["trochlear_palsy", "lr_resection_6mm"]})
    g = b.model.actuator_gainprm
    so_l = b.model.actuator("L_SO").id
    so_r = b.model.actuator("R_SO").id
    assert g[so_l, 2] == 0.0 and g[so_r, 2] > 0.0
    assert [c.name for c in b.conditions["L"]] == ["trochlear_palsy", "lr_resection_6mm"] and b.conditions["R"] == ()
    with pytest.raises(ValueError, match="for two eyes name the eye"):
        BinocularPlant(condition="trochlear_palsy")
    with pytest.raises(ValueError, match="unknown eye\\(s\\) \\['X'\\]"):
        BinocularPlant(condition={"X": "trochlear_palsy"})


def test_every_env_takes_the_condition():
    import gymnasium as gym

    import oculomotor_env  # noqa: F401

    for env_id in ("Oculomotor/Saccade-v0", "Oculomotor/Fixation-v0", "Oculomotor/Pursuit-v0"):
        env = gym.make(env_id, condition=Condition("half_LR", ("LR",), 0.5))
        assert [c.name for c in env.unwrapped.plant.conditions] == ["half_LR"]
        if env_id == "Oculomotor/Fixation-v0":  # (a saccade env's reset computes the palsied eye's start states)
            env.reset(seed=0)
        env.close()
    for env_id in ("Oculomotor/BinocularFixation-v0", "Oculomotor/BinocularSaccade-v0", "Oculomotor/BinocularPursuit-v0"):
        env = gym.make(env_id, condition={"R": "abducens_palsy_partial"})
        assert env.unwrapped.plant.conditions["R"][0].name == "abducens_palsy_partial"
        if env_id == "Oculomotor/BinocularFixation-v0":
            env.reset(seed=0)
        if env_id == "Oculomotor/BinocularSaccade-v0":  # its start states come from palsied monocular plants
            assert [c.name for c in env.unwrapped._eye_plants["R"].conditions] == ["abducens_palsy_partial"]
            assert env.unwrapped._eye_plants["L"].conditions == ()
        env.close()


def test_the_healthy_hess_chart_is_flat_where_it_is_measured():
    """15 deg right (the chart's largest healthy deviation, 0.04 deg, is there), each eye fixing: within 0.5 deg
    (docs/clinic/healthy has all 9 positions)."""
    from oculomotor_env.analysis.clinic.checks import FLAT_TOL_DEG, condition_checks
    from oculomotor_env.analysis.clinic.hess import hess_chart

    chart = hess_chart(None, positions=[(15.0, 0.0)])
    rows = [r for c in chart["charts"].values() for r in c["rows"]]
    assert len(rows) == 2 and all(r["fixing_reached"] for r in rows)
    assert all(abs(r["eso_deg"]) <= FLAT_TOL_DEG and abs(r["hyper_deg"]) <= FLAT_TOL_DEG for r in rows)
    (check,) = condition_checks(chart)
    assert check["result"] == "pass"


@pytest.mark.slow
def test_an_lr_palsy_chart_shows_the_expected_pattern(tmp_path):
    from oculomotor_env.analysis.clinic.checks import write_outputs
    from oculomotor_env.analysis.clinic.hess import hess_chart

    chart = hess_chart("abducens_palsy_partial", positions=[(0.0, 0.0), (15.0, 0.0), (-15.0, 0.0)])
    checks = write_outputs(chart, tmp_path)
    assert [c["result"] for c in checks] == ["pass", "pass"]
    assert (tmp_path / "hess.png").stat().st_size > 1000 and "## Checks" in (tmp_path / "report.md").read_text()
    mirrored = hess_chart("abducens_palsy_partial", eye="L", positions=[(0.0, 0.0), (-15.0, 0.0), (15.0, 0.0)])
    from oculomotor_env.analysis.clinic.checks import condition_checks

    assert [c["result"] for c in condition_checks(mirrored)] == ["pass", "pass"]


def test_the_clinic_page_summarises_the_committed_charts():
    from oculomotor_env.analysis.clinic.checks import DOC_CONDITIONS, format_summary

    page = (ROOT / "docs" / "clinic.md").read_text()
    table = page.split("<!-- clinic-checks:start -->\n")[1].split("\n<!-- clinic-checks:end -->")[0]
    assert table == format_summary(ROOT / "docs" / "clinic")
    for name in DOC_CONDITIONS:
        assert (ROOT / "docs" / "clinic" / name / "hess.png").exists(), name


def test_the_hess_command_refuses_bad_input_in_one_line(tmp_path, capsys):
    from oculomotor_env.cli import main

    assert main(["hess", "--condition", "no_such", "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "not a named condition or surgery" in err


def test_a_partial_lr_palsy_slows_abducting_saccades_only():
    """Under the QP on the palsied plant: a 10 deg abducting saccade slower than on the healthy plant, an
    adducting one within 2 % (the LR is the abductor; Metz et al. 1970)."""
    from oculomotor_env.analysis.clinic.dynamics import saccade_dynamics

    palsied = saccade_dynamics("abducens_palsy_partial", amplitudes=(10.0,))
    healthy = saccade_dynamics(None, amplitudes=(10.0,))
    (pa,), (ha,) = palsied["abducting"], healthy["abducting"]
    (pd,), (hd,) = palsied["adducting"], healthy["adducting"]
    assert pa["peak_velocity_deg_s"] < 0.95 * ha["peak_velocity_deg_s"] and pa["reached"] and ha["reached"]
    assert pd["peak_velocity_deg_s"] == pytest.approx(hd["peak_velocity_deg_s"], rel=0.02)
    assert pa["duration_ms"] >= ha["duration_ms"]


def test_the_clinic_page_summarises_the_committed_dynamics():
    from oculomotor_env.analysis.clinic.dynamics import DOC_CONDITIONS, format_summary

    page = (ROOT / "docs" / "clinic.md").read_text()
    table = page.split("<!-- clinic-dynamics:start -->\n")[1].split("\n<!-- clinic-dynamics:end -->")[0]
    assert table == format_summary(ROOT / "docs" / "clinic")
    for name in DOC_CONDITIONS:
        for w in ("qp", "ppo"):
            assert (ROOT / "docs" / "clinic" / name / f"dynamics_{w}" / "report.md").exists(), (name, w)


# ------------------------------------------------------------------ the compartment variant
def test_the_compartment_variant_splits_the_lr_into_two_independent_halves():
    """lr_compartments: LR_GLS, LR_OLS, LR_GLI, LR_OLI whose forces add up to the LR's layers; the
    compartments insert half an insertion width apart on the globe, the superior one elevating, the
    inferior one depressing; at rest the LR's insertional force is the default plant's within 0.1 g."""
    from oculomotor_env.params import load_params

    p, d = Plant(variant="lr_compartments"), Plant()
    assert p.strand_names[:4] == ("LR_GLS", "LR_OLS", "LR_GLI", "LR_OLI") and p.strand_names[4:] == d.strand_names[2:]
    force = {s.name: s.max_force for s in p.plant_model.strands}
    base = {s.name: s.max_force for s in d.plant_model.strands}
    assert force["LR_GLS"] + force["LR_GLI"] == pytest.approx(base["LR_GL"])
    assert force["LR_OLS"] + force["LR_OLI"] == pytest.approx(base["LR_OL"])
    m = p.model
    a, b = (m.site(f"LR_insertion_{c}").pos for c in ("superior", "inferior"))
    r = np.linalg.norm(a)
    width = load_params()["compartments"]["LR"]["insertion_width"].si
    assert r * math.acos(np.dot(a, b) / r**2) == pytest.approx(0.5 * width, rel=1e-6) and a[2] > 0 > b[2]
    arms = p.moment_arms_mm()  # -y is elevation
    assert arms[0, 1] < 0 < arms[2, 1] and arms[0, 2] < 0 and arms[2, 2] < 0  # both abduct
    p.reset(), d.reset()
    assert p.insertion_tension_g[0] == pytest.approx(d.insertion_tension_g[0], abs=0.1)


def test_a_compartmental_palsy_silences_its_compartment_only():
    healthy = Plant(variant="lr_compartments")
    sc = Plant(variant="lr_compartments", condition="lr_superior_compartment_palsy")
    whole = Plant(variant="lr_compartments", condition="abducens_palsy_partial")
    gh, gs, gw = (x.model.actuator_gainprm[: healthy.n_strands, 2] for x in (healthy, sc, whole))
    for i, name in enumerate(healthy.strand_names):
        assert gs[i] == (0.0 if name in ("LR_GLS", "LR_OLS") else gh[i]), name
        assert gw[i] == pytest.approx(0.5 * gh[i] if name.startswith("LR_") else gh[i]), name
    with pytest.raises(ValueError, match="does not split into compartments; use variant='lr_compartments'"):
        Plant(condition="lr_superior_compartment_palsy")
    with pytest.raises(ValueError, match="compartment = 'middle'; allowed: superior, inferior"):
        Condition("x", ("LR",), 0.0, compartment="middle")


def test_the_loader_and_the_parameter_file_refuse_a_bad_compartment(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text("[conditions.x]\ndescription = 'd'\nmuscles = ['LR']\ncompartment = 'middle'\n"
                 "force_gain = { value = 0.0, unit = '1', status = 'estimate', source = 's' }\n")
    with pytest.raises(ParameterError, match=r"bad.toml: \[conditions.x\]: condition 'x': compartment = 'middle'"):
        load_conditions(f)
    with pytest.raises(ParameterError, match=r"compartments.LR.superior_fraction = 1.2 is invalid"):
        load_params().with_overrides({"compartments.LR.superior_fraction": 1.2})


def test_the_qp_keeps_each_compartments_ol_above_its_gl():
    """The paper's OL >= GL + 0.05 in fixation, per compartment, and the target reached (15 deg abduction)."""
    from agents.qp import QPController

    p = Plant(variant="lr_compartments")
    ctrl = QPController(p, control_interval=0.01, horizon=0.01, linearization="linear")
    p.reset(gaze_deg=(15.0, 0.0))
    ctrl.fixate((15.0, 0.0))
    for _ in range(150):
        ctrl.step()
    u = dict(zip(p.strand_names, p.innervation))
    assert u["LR_OLS"] - u["LR_GLS"] >= 0.05 - 1e-6 and u["LR_OLI"] - u["LR_GLI"] >= 0.05 - 1e-6
    assert u["LR_GLS"] > 0.1 and u["LR_GLI"] > 0.1
    assert abs(p.fick_deg[0] - 15.0) < 0.2


def test_the_clinic_page_gives_the_committed_answer_to_the_compartment_question():
    from oculomotor_env.analysis.clinic.compartmental import format_summary

    page = (ROOT / "docs" / "clinic.md").read_text()
    block = page.split("<!-- clinic-compartmental:start -->\n")[1].split("\n<!-- clinic-compartmental:end -->")[0]
    assert block == format_summary(ROOT / "docs" / "clinic" / "compartmental")
    for f in ("report.md", "hess.png", "saccades.png"):
        assert (ROOT / "docs" / "clinic" / "compartmental" / f).exists(), f


@pytest.mark.slow
def test_a_compartmental_palsy_and_its_match_in_primary_position():
    """In primary position the QP holds the LR with its OLs alone, in equal parts, so silencing the
    superior compartment removes what a whole-LR gain of 1 - superior_fraction removes: the matched gain."""
    from oculomotor_env.analysis.clinic.compartmental import _compartment_palsy, matched_gain, static_deviation

    eso = static_deviation(_compartment_palsy(), (0.0, 0.0))["eso_deg"]
    assert 0.05 < eso < 1.0
    assert matched_gain(eso, (0.0, 0.0)) == pytest.approx(0.5, abs=0.01)
