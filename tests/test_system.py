"""The SSP system structure, the master algorithm and the report's experiments."""

from __future__ import annotations

import shutil
import zipfile
from pathlib import Path

import control
import fmpy
import numpy as np
import pytest
from conftest import QUIET_PLANT as QUIET
from lxml import etree

from quadcosim import ssp
from quadcosim.fmus import model
from quadcosim.orchestrator.builds import experiment_archives
from quadcosim.orchestrator.engine.stepping import DEFAULT_LOOP
from quadcosim.orchestrator.engine.structure import NS, SCHEMA_DIR, read_ssd, read_ssv
from quadcosim.orchestrator.experiments import simulate
from quadcosim.orchestrator.reference import parameters_with, simulate_reference

EXPERIMENTS = ["fig3-regulation", "fig4-spiral", "fig6-force-k0", "fig7-force-k09", "fig8-circle-force"]


def validates(path: Path, schema: str) -> bool:
    validator = etree.XMLSchema(file=str(SCHEMA_DIR / schema))
    return validator.validate(etree.parse(str(path)))


# -- the system structure ----------------------------------------------------------

def test_ssd_and_ssvs_validate_against_fmpys_ssp_schemas():
    assert validates(ssp.DIR / "SystemStructure.ssd", "SystemStructureDescription.xsd")
    assert sorted(p.stem for p in ssp.DIR.glob("*.ssv")) == EXPERIMENTS
    for name in EXPERIMENTS:
        assert validates(ssp.DIR / f"{name}.ssv", "SystemStructureParameterValues.xsd")


def test_ssd_wires_the_loop_of_fig_2(archive, tmp_path):
    """The shipped SSD's connections, read (with the connectors the archive adds) from an archive's copy."""
    with zipfile.ZipFile(archive) as zf:
        zf.extractall(tmp_path)
    s = read_ssd(tmp_path / "SystemStructure.ssd")
    assert set(s.components) == {"plant", "estimator", "admittance", "controller", "trajectory", "human"}
    wires = {(c.start, c.end) for c in s.connections}
    expected = (
        [(("trajectory", n), ("admittance", n)) for n in model.DESIRED_NAMES]
        + [(("trajectory", "psid"), ("controller", "psir"))]
        + [(("human", n), ("plant", n)) for n in model.FORCE_NAMES]
        + [(("admittance", n), ("controller", n)) for n in model.REFERENCE_NAMES]
        + [(("estimator", n), ("controller", n)) for n in model.STATE_NAMES]
        + [(("estimator", n), ("admittance", n)) for n in model.FORCE_NAMES]
        + [(("controller", n), (block, n)) for n in model.INPUT_NAMES for block in ("plant", "estimator")]
        + [(("plant", n), ("estimator", n)) for n in model.MEASUREMENT_NAMES]
    )
    assert wires == set(expected)
    # every input of every block is driven, and every signal has its unit
    driven = {end for _, end in wires}
    for name, spec in s.components.items():
        for c in spec.connectors.values():
            if c.kind != "parameter":
                assert c.unit, f"{name}.{c.name} has no unit"
            if c.kind == "input":
                assert (name, c.name) in driven


def test_ssd_states_its_experiment_and_step_for_omsimulator_and_osp(archive, tmp_path):
    root = etree.parse(str(ssp.DIR / "SystemStructure.ssd")).getroot()
    experiment = root.find("ssd:DefaultExperiment", NS)
    assert float(experiment.get("startTime")) == 0 and float(experiment.get("stopTime")) > 0
    oms = root.find("ssd:System/ssd:Annotations/ssc:Annotation[@type='org.openmodelica']/oms:Annotations/"
                    "oms:SimulationInformation/oms:FixedStepMaster", NS)
    osp = root.find("ssd:DefaultExperiment/ssd:Annotations/ssc:Annotation[@type='com.opensimulationplatform']/"
                    "osp:Algorithm/osp:FixedStepAlgorithm", NS)
    assert float(oms.get("stepSize")) == 1e-3 and float(osp.get("baseStepSize")) == 1e-3
    with zipfile.ZipFile(archive) as zf:
        zf.extractall(tmp_path)
    assert read_ssd(tmp_path / "SystemStructure.ssd").step_size == 1e-3


@pytest.mark.parametrize("name, stop, values", [
    ("fig3-regulation", 20, {"admittance.bypass": True, "trajectory.px": -3.0, "trajectory.py": 3.0,
                             "trajectory.pz": 10.0}),
    ("fig4-spiral", 50, {"admittance.bypass": True, "trajectory.mode": 1, "trajectory.radius": 1.0,
                         "trajectory.omega": 1.0, "trajectory.climb": 2.0}),
    ("fig6-force-k0", 20, {"admittance.Kx": 0.0, "admittance.Ky": 0.0, "human.amplitude_x": 3.0,
                           "human.amplitude_y": 1.0, "human.t_start": 1.0, "human.t_end": 6.0}),
    ("fig7-force-k09", 20, {"admittance.Kx": 0.9, "admittance.Ky": 0.9, "human.amplitude_x": 3.0,
                            "human.t_start": 1.0, "human.t_end": 6.0}),
    ("fig8-circle-force", 40, {"admittance.Kx": 0.9, "trajectory.mode": 1, "trajectory.radius": 1.0,
                               "human.amplitude_x": 3.0, "human.amplitude_y": 1.0, "human.t_start": 20.0,
                               "human.t_end": 25.0}),
])
def test_each_ssv_holds_its_published_experiment(name, stop, values):
    pset = read_ssv(ssp.DIR / f"{name}.ssv")
    assert pset.stop_time == stop
    for key, value in values.items():
        assert pset.values[key] == value, key


@pytest.mark.parametrize("build", ["pythonfmu", "native"])
def test_archive_holds_the_ssd_fmus_and_ssvs(archive, request, tmp_path, build):
    if build == "native":
        archive = request.getfixturevalue("native_archive")
        assert archive.name == "quadcopter-native.ssp"
    with zipfile.ZipFile(archive) as zf:
        names = set(zf.namelist())
        zf.extractall(tmp_path)
    assert "SystemStructure.ssd" in names
    assert {f"resources/{c}.fmu" for c in ("plant", "estimator", "admittance", "controller", "trajectory",
                                          "human")} <= names
    assert {f"{e}.ssd" for e in EXPERIMENTS} <= names
    assert {f"resources/{e}.ssv" for e in EXPERIMENTS} <= names
    for ssd in ("SystemStructure", *EXPERIMENTS):
        assert validates(tmp_path / f"{ssd}.ssd", "SystemStructureDescription.xsd"), ssd
    for spec in read_ssd(tmp_path / "SystemStructure.ssd").components.values():
        assert spec.source.is_file()


def test_each_native_experiment_has_a_model_exchange_archive_that_asks_omsimulator_for_cvode(native_archive,
                                                                                             tmp_path):
    """``quadcopter-native-me/EXPERIMENT.ssp``: the experiment's own archive, its SSD (valid SSP) telling
    OMSimulator to integrate the system with CVODE at quadcosim's tolerance and the communication step as the
    largest step, in place of the fixed-step master."""
    for name, path in experiment_archives(native_archive, "me").items():
        assert path.parent.name == "quadcopter-native-me"
        with zipfile.ZipFile(path) as zf:
            zf.extract("SystemStructure.ssd", tmp_path / name)
        ssd = tmp_path / name / "SystemStructure.ssd"
        assert validates(ssd, "SystemStructureDescription.xsd"), name
        information = etree.parse(str(ssd)).find("ssd:System/ssd:Annotations/ssc:Annotation/oms:Annotations/"
                                                 "oms:SimulationInformation", NS)
        [solver] = list(information)
        assert solver.tag == f"{{{NS['oms']}}}VariableStepSolver" and solver.get("description") == "cvode"
        assert float(solver.get("relativeTolerance")) == 1e-8 and float(solver.get("maximumStepSize")) == 1e-3
        assert len(read_ssd(ssd).components) == 6


@pytest.mark.parametrize("build", ["pythonfmu", "native"])
def test_archive_ssd_declares_every_variable_of_every_fmu_with_its_kind_type_and_unit(archive, request, tmp_path,
                                                                                   build):
    archive = request.getfixturevalue("native_archive") if build == "native" else archive
    with zipfile.ZipFile(archive) as zf:
        zf.extractall(tmp_path)
    ssd = etree.parse(str(tmp_path / "SystemStructure.ssd"))
    for spec in read_ssd(tmp_path / "SystemStructure.ssd").components.values():
        md = fmpy.read_model_description(str(spec.source))
        declared = {c.get("name"): c for c in ssd.findall(f".//ssd:Component[@name='{spec.name}']/ssd:Connectors/"
                                                          "ssd:Connector", NS)}
        variables = {v.name: v for v in md.modelVariables if v.causality in ("parameter", "input", "output")}
        assert set(declared) == set(variables), spec.name
        for name, v in variables.items():
            assert declared[name].get("kind") == v.causality
            [kind] = list(declared[name])
            assert etree.QName(kind).localname == v.type
            assert kind.get("unit") == v.unit
    units = {u.get("name") for u in ssd.findall("ssd:Units/ssc:Unit", NS)}
    assert {c.get("unit") for c in ssd.findall(".//ssd:Connector/ssc:Real", NS)} <= units


def _bindings(ssd: Path) -> dict[str, list[str]]:
    """Each component's bound parameter set names, in order."""
    tree = etree.parse(str(ssd))
    return {c.get("name"): [p.get("name") for p in c.findall("ssd:ParameterBindings/ssd:ParameterBinding/"
                                                             "ssd:ParameterValues/ssv:ParameterSet", NS)]
            for c in tree.findall("ssd:System/ssd:Elements/ssd:Component", NS)}


def _conflicts(ssd: Path) -> list[str]:
    """The parameters that one component's bindings set to different values, straight from the XML."""
    conflicting = []
    for component in etree.parse(str(ssd)).findall("ssd:System/ssd:Elements/ssd:Component", NS):
        seen = {}
        for p in component.findall("ssd:ParameterBindings/ssd:ParameterBinding//ssv:Parameter", NS):
            value = p[0].get("value")
            if seen.setdefault(p.get("name"), value) != value:
                conflicting.append(f"{component.get('name')}.{p.get('name')}")
    return conflicting


@pytest.mark.parametrize("build", ["pythonfmu", "native"])
def test_every_ssd_of_an_archive_binds_one_experiment_under_a_name_of_its_own(archive, request, tmp_path, build):
    """SystemStructure.ssd binds the default experiment alone and EXPERIMENT.ssd its own, so that a strict reader
    (every binding in order), OMSimulator (the last) and libcosim (the first) read one experiment alike; the
    SSDs' names, which OMSimulator keys an archive's SSDs by, are distinct; each experiment's own archive binds
    it in its SystemStructure.ssd.  The bindings and resources/EXPERIMENT.ssv hold the published values."""
    archive = request.getfixturevalue("native_archive") if build == "native" else archive
    with zipfile.ZipFile(archive) as zf:
        zf.extractall(tmp_path / "archive")
    ssds = {"SystemStructure": ssp.DEFAULT_EXPERIMENT, **{name: name for name in EXPERIMENTS}}
    names = [etree.parse(str(tmp_path / "archive" / f"{ssd}.ssd")).getroot().get("name") for ssd in ssds]
    assert len(set(names)) == len(names) and names[0] == "quadcopter"
    own = experiment_archives(archive)
    assert set(own) == set(EXPERIMENTS)
    for name in EXPERIMENTS:
        with zipfile.ZipFile(own[name]) as zf:
            zf.extractall(tmp_path / name)
    read_by_default = [(tmp_path / "archive" / f"{ssd}.ssd", experiment) for ssd, experiment in ssds.items()]
    read_by_default += [(tmp_path / name / "SystemStructure.ssd", name) for name in EXPERIMENTS]
    for ssd, experiment in read_by_default:
        assert all(bound == [experiment] for bound in _bindings(ssd).values()), ssd
        assert _conflicts(ssd) == [], ssd
        published = read_ssv(ssp.DIR / f"{experiment}.ssv")
        structure = read_ssd(ssd)
        assert structure.stop_time == published.stop_time
        assert structure.bindings.name == experiment and structure.bindings.values == published.values
        carried = read_ssv(ssd.parent / "resources" / f"{experiment}.ssv")
        assert (carried.name, carried.values, carried.stop_time) == (experiment, published.values,
                                                                      published.stop_time)


def test_bindings_are_read_in_document_order_as_ssp_specifies(archive, tmp_path):
    """A component bound twice: the later value of a parameter replaces the earlier one, the others add up."""
    with zipfile.ZipFile(archive) as zf:
        zf.extractall(tmp_path)
    ssd = etree.parse(str(tmp_path / "SystemStructure.ssd"))
    for bound in ssd.findall(".//ssd:ParameterBindings", NS):  # the archive's own: the default experiment
        bound.getparent().remove(bound)
    human = ssd.find("ssd:System/ssd:Elements/ssd:Component[@name='human']", NS)
    bindings = etree.SubElement(human, f"{{{NS['ssd']}}}ParameterBindings")
    for set_name, values in (("first", {"t_start": "1.0", "t_end": "6.0"}), ("second", {"t_start": "2.0"})):
        pset = etree.SubElement(etree.SubElement(etree.SubElement(bindings, f"{{{NS['ssd']}}}ParameterBinding"),
                                                 f"{{{NS['ssd']}}}ParameterValues"),
                                f"{{{NS['ssv']}}}ParameterSet", version="1.0", name=set_name)
        parameters = etree.SubElement(pset, f"{{{NS['ssv']}}}Parameters")
        for key, value in values.items():
            etree.SubElement(etree.SubElement(parameters, f"{{{NS['ssv']}}}Parameter", name=key),
                             f"{{{NS['ssv']}}}Real", value=value)
    ssd.write(str(tmp_path / "twice.ssd"))
    structure = read_ssd(tmp_path / "twice.ssd")
    assert structure.bindings.values == {"human.t_start": 2.0, "human.t_end": 6.0}
    assert structure.bindings.name == structure.name  # two names: the reading is the SSD's own
    assert structure.parameter_sets["first"].values == {"human.t_start": 1.0, "human.t_end": 6.0}


def test_the_master_runs_the_archives_default_and_its_experiments_as_their_ssvs(archive):
    """Differential: told nothing, the master runs what SystemStructure.ssd binds, the default experiment; a
    named experiment (from the archive's resources) replaces it, as its SSV does; --set goes on top."""
    def run(experiment, **overrides):
        return simulate(archive, experiment, stop_time=2.0, overrides=overrides, progress=False)
    default = run(None)
    np.testing.assert_array_equal(default.data, run(ssp.DIR / f"{ssp.DEFAULT_EXPERIMENT}.ssv").data)
    assert default["human.Fx"].max() == 3.0
    regulation = run("fig3-regulation")
    np.testing.assert_array_equal(regulation.data, run(ssp.DIR / "fig3-regulation.ssv").data)
    assert regulation["human.Fx"].max() == 0.0 and regulation["trajectory.zd"][0] == 10.0
    changed = run("fig7-force-k09", **{"admittance.Kx": 2.0})
    np.testing.assert_array_equal(changed.data, run(ssp.DIR / "fig7-force-k09.ssv", **{"admittance.Kx": 2.0}).data)
    assert not np.array_equal(changed["admittance.xr"], default["admittance.xr"])


def test_jacobi_stepping_differs_from_the_ordered_master_by_order_h(archive):
    """Jacobi stepping delays each feed-through by a step: its difference from the ordered master is O(h)."""
    deviation = {}
    for h in (2e-3, 1e-3, 5e-4):
        runs = [simulate(archive, "fig7-force-k09", stop_time=4.0, step_size=h, overrides=QUIET, progress=False,
                         algorithm=algorithm) for algorithm in ("ordered", "jacobi")]
        deviation[h] = float(np.abs(runs[0]["plant.x"] - runs[1]["plant.x"]).max())
    assert 1.8 < deviation[2e-3] / deviation[1e-3] < 2.2 and 1.8 < deviation[1e-3] / deviation[5e-4] < 2.2, deviation


# -- the experiments: co-simulation against the monolithic reference -------------------

@pytest.fixture(scope="session")
def quiet_runs(archive):
    """Each experiment, co-simulated and by the reference, with the measurement noise off."""
    runs = {}
    for name in EXPERIMENTS:
        pset = read_ssv(ssp.DIR / f"{name}.ssv")
        cosim = simulate(archive, name, overrides=QUIET, progress=False)
        reference = simulate_reference(pset.stop_time, 1e-3, {**pset.values, **QUIET})
        runs[name] = cosim, reference
    return runs


@pytest.mark.parametrize("name", EXPERIMENTS)
def test_cosimulation_equals_the_monolithic_reference(quiet_runs, name):
    cosim, reference = quiet_runs[name]
    np.testing.assert_array_equal(cosim.time, reference["time"])
    assert set(reference) - {"time"} <= set(cosim.names)
    for signal in set(reference) - {"time"}:
        np.testing.assert_allclose(cosim[signal], reference[signal], atol=1e-9, rtol=0, err_msg=signal)


@pytest.mark.parametrize("name", ["fig4-spiral", "fig8-circle-force"])
def test_cosimulation_equals_the_monolithic_reference_with_the_other_controller_form(archive, name):
    """Fig. 4 without the reference's rate, Fig. 8 with it: the two forms of eq. (24) both agree."""
    pset = read_ssv(ssp.DIR / f"{name}.ssv")
    flipped = {**QUIET, "controller.reference_rate": not pset.values.get("controller.reference_rate", False)}
    cosim = simulate(archive, name, stop_time=10.0, overrides=flipped, progress=False)
    reference = simulate_reference(10.0, 1e-3, {**pset.values, **flipped})
    for signal in set(reference) - {"time"}:
        np.testing.assert_allclose(cosim[signal], reference[signal], atol=1e-9, rtol=0, err_msg=signal)


def test_noise_streams_agree_too(archive):
    pset = read_ssv(ssp.DIR / "fig7-force-k09.ssv")
    cosim = simulate(archive, "fig7-force-k09", stop_time=2.0, overrides={"plant.seed": 11}, progress=False)
    reference = simulate_reference(2.0, 1e-3, {**pset.values, "plant.seed": 11})
    for signal in ("plant.meas_x", "estimator.Fx", "plant.x", "controller.q_cmd"):
        np.testing.assert_allclose(cosim[signal], reference[signal], atol=1e-9, rtol=0)


def test_time_is_the_decimal_k_over_1000(quiet_runs):
    cosim, _ = quiet_runs["fig6-force-k0"]
    np.testing.assert_array_equal(cosim.time, np.arange(20001) / 1000)


def test_initial_outputs_propagate_through_connections_before_t0(archive, quiet_runs):
    tracking = simulate(archive, "fig8-circle-force", stop_time=0.01, progress=False,
                        overrides={**QUIET, "admittance.track_desired_motion": True})
    # tracking X_d, the admittance starts on it, read through its connection at initialisation
    assert tracking["admittance.xr"][0] == 1.0 and tracking["admittance.vyr"][0] == 1.0
    circle, _ = quiet_runs["fig8-circle-force"]
    # by default it starts at rest where the vehicle starts, the origin
    assert circle["admittance.xr"][0] == 0.0 and circle["admittance.vyr"][0] == 0.0
    regulation, _ = quiet_runs["fig3-regulation"]
    assert regulation["admittance.zr"][0] == 10.0
    # and the controller's first command already acts on it: eq. (9), T = -m kzp (z_r - z)
    assert regulation["controller.T"][0] == pytest.approx(-2.0 * 20 * 10.0)


# -- what the report states -----------------------------------------------------------------

def test_fig6_ends_near_15_4_and_stays(quiet_runs):
    r, _ = quiet_runs["fig6-force-k0"]
    x, y, t = r["plant.x"], r["plant.y"], r.time
    assert abs(x[-1] - 15) < 1.0 and abs(y[-1] - 4) < 0.6
    # it stays: over the last 2 s it moves by less than 1 % of the way it was pushed
    late = t >= 18.0
    assert np.ptp(x[late]) < 0.01 * x[-1] and np.ptp(y[late]) < 0.01 * y[-1]
    assert np.hypot(r["plant.vx"][-1], r["plant.vy"][-1]) < 0.06


def test_fig7_moves_towards_3_1_and_returns(quiet_runs):
    r, _ = quiet_runs["fig7-force-k09"]
    x, y = r["plant.x"], r["plant.y"]
    assert abs(x.max() - 3) < 0.5 and abs(y.max() - 1) < 0.2
    assert abs(x[-1]) < 0.1 * x.max() and abs(y[-1]) < 0.1 * y.max()


def test_fig7_vehicle_lags_its_reference_as_published(quiet_runs):
    """Fed X_r alone, the controller damps the vehicle's own velocity: the published Fig. 7 peaks about
    0.6 s after x_r, and on the way back the vehicle stays above x_r."""
    r, _ = quiet_runs["fig7-force-k09"]
    t, x, xr = r.time, r["plant.x"], r["admittance.xr"]
    assert 0.4 <= t[x.argmax()] - t[xr.argmax()] <= 0.8
    at_12 = np.searchsorted(t, 12.0)
    assert x[at_12] - xr[at_12] > 0


def test_fig4_spiral_runs_just_outside_the_desired_circle_only_with_the_reference_rate(quiet_runs, archive):
    """The published spiral lies just outside the circle of radius 1: the controller fed Ẋ_d (eq. 13)
    gives that; fed X_d alone it runs inside."""
    def radius(r):
        late = r.time >= 10.0
        return np.hypot(r["plant.x"][late], r["plant.y"][late])
    with_rate, _ = quiet_runs["fig4-spiral"]
    assert 1.0 < radius(with_rate).min() and radius(with_rate).max() < 1.1
    without = simulate(archive, "fig4-spiral", stop_time=20.0, progress=False,
                       overrides={**QUIET, "controller.reference_rate": False})
    assert radius(without).max() < 1.0


def test_fig3_reaches_the_goal(quiet_runs):
    r, _ = quiet_runs["fig3-regulation"]
    final = np.array([r["plant.x"][-1], r["plant.y"][-1], r["plant.z"][-1]])
    np.testing.assert_allclose(final, [-3, 3, 10], atol=0.01)


def test_fig8_returns_to_its_circle_after_the_push(quiet_runs):
    r, _ = quiet_runs["fig8-circle-force"]
    t = r.time
    pset = read_ssv(ssp.DIR / "fig8-circle-force.ssv")
    unpushed = simulate_reference(pset.stop_time, 1e-3, {**pset.values, **QUIET, "human.amplitude_x": 0.0,
                                                          "human.amplitude_y": 0.0})
    distance = np.hypot(r["plant.x"] - unpushed["plant.x"], r["plant.y"] - unpushed["plant.y"])
    during, late = distance[(t >= 20) & (t < 30)], distance[t >= 37]
    assert distance[t < 20].max() < 1e-9  # nothing differs before the push
    assert during.max() > 1.0  # the push bends the path
    assert late.max() < 0.15 * during.max()  # and it comes back to the circle it flew
    assert late.max() < distance[(t >= 30) & (t < 33)].max()  # still converging


def circle_before_push(r):
    """Over 10 s <= t < 20 s: |X_r| / |X_d| and the largest distance |X_r - X_d|."""
    t = r.time
    before = (t >= 10) & (t < 20)
    radius = np.hypot(r["admittance.xr"], r["admittance.yr"])[before] / np.hypot(r["trajectory.xd"],
                                                                                  r["trajectory.yd"])[before]
    error = np.hypot(r["admittance.xr"] - r["trajectory.xd"], r["admittance.yr"] - r["trajectory.yd"])[before]
    return radius, error.max()


def test_fig8_reference_follows_the_circle_shrunk_and_lagging_as_published(quiet_runs):
    r, _ = quiet_runs["fig8-circle-force"]
    radius, _ = circle_before_push(r)
    assert 0.55 <= radius.min() and radius.max() <= 0.75
    # X_r starts at the vehicle's initial position, not on the circle
    assert r["admittance.xr"][0] == r["plant.x"][0] == 0.0


def test_fig8_tracking_desired_motion_follows_the_circle(archive):
    r = simulate(archive, "fig8-circle-force", stop_time=20.0, progress=False,
                 overrides={**QUIET, "admittance.track_desired_motion": True})
    _, error = circle_before_push(r)
    assert error < 0.01


def test_fig8_default_admittance_is_eq_16_closed_with_python_control(quiet_runs):
    """Before the push the switch passes nothing, so the loop is linear: python-control closes it.

    The admittance is written here from eq. (16) alone, Ẍ_r = M⁻¹(F − D Ẋ_r + K (X_d − X_r)), and
    each block is sampled with a zero-order hold as the co-simulation steps it; X_d is the circle.
    """
    r, _ = quiet_runs["fig8-circle-force"]
    p = parameters_with(read_ssv(ssp.DIR / "fig8-circle-force.ssv").values)
    h, M, D, K = 1e-3, 2.0, p["admittance"]["Dx"], p["admittance"]["Kx"]
    assert (p["admittance"]["Mx"], p["admittance"]["Ky"]) == (M, K)
    pl, es, co = p["plant"], p["estimator"], p["controller"]
    vehicle = [pl[n] for n in model.VEHICLE_PARAMETERS]
    plant = model.plant_matrices(*vehicle)
    estimator = model.kalman_filter(*(es[n] for n in model.VEHICLE_PARAMETERS + model.COVARIANCE_PARAMETERS))
    K_xi, K_r = model.controller_gains(*(co[n] for n in model.GAIN_NAMES), co["m"], co["g"], False,
                                        co["reference_rate"])
    I3, Z3 = np.eye(3), np.zeros((3, 3))
    # (X_r, v_r) driven by X_d; outputs (X_r, v_r, a_r)
    A_ad = np.block([[Z3, I3], [-K / M * I3, -D / M * I3]])
    B_ad = np.vstack([Z3, K / M * I3])
    C_ad = np.vstack([np.eye(6), A_ad[3:]])
    D_ad = np.vstack([np.zeros((6, 3)), B_ad[3:]])
    u, y, xh, ref = ([f"{k}{i}" for i in range(n)] for k, n in (("u", 4), ("y", 6), ("xh", 18), ("r", 9)))
    blocks = [
        control.ss(plant.A, plant.B[:, :4], np.vstack([plant.C, np.eye(15)[:2]]), 0,
                   inputs=u, outputs=y + ["x", "y"], name="plant"),
        control.ss(estimator.A, estimator.B, estimator.C, 0, inputs=u + y, outputs=xh, name="estimator"),
        control.ss(A_ad, B_ad, C_ad, D_ad, inputs=["xd", "yd", "zd"], outputs=ref, name="admittance"),
    ]
    sampled = [control.sample_system(b, h, method="zoh") for b in blocks]
    controller = control.ss([], [], [], np.hstack([K_xi, K_r[:, :9]]), dt=h, inputs=xh[:15] + ref,
                            outputs=u, name="controller")
    loop = control.interconnect([*sampled, controller], inputs=["xd", "yd", "zd"], outputs=["x", "y", "r0", "r1"],
                                check_unused=False)
    t = r.time[r.time < 20.0]
    desired = np.vstack([r["trajectory.xd"], r["trajectory.yd"], r["trajectory.zd"]])[:, :len(t)]
    response = control.forced_response(loop, t, desired)
    for i, signal in enumerate(["plant.x", "plant.y", "admittance.xr", "admittance.yr"]):
        np.testing.assert_allclose(r[signal][:len(t)], response.outputs[i], atol=1e-9, rtol=0, err_msg=signal)


# -- convergence to the continuous-time loop ---------------------------------------------------

def continuous_loop(parameters):
    """The full linear loop of Fig. 2 in continuous time, assembled with python-control.

    The switch is taken out (it passes F̂ as it is), X_d = 0 and ψ_r = 0; the input is the push F.
    """
    p = parameters
    pl, es, ad, co = p["plant"], p["estimator"], p["admittance"], p["controller"]
    vehicle = [pl[n] for n in ("m", "Ix", "Iy", "Iz", "T1", "T2", "g")]
    plant = model.plant_matrices(*vehicle)
    aug = model.augmented_model(*vehicle)
    W = np.diag([es["W_state"]] * 15 + [es["W_force"]] * 3)
    V = np.diag([es["V_position"]] * 3 + [es["V_attitude"]] * 3)
    est = model.estimator_system(aug, model.kalman_gain(aug.A, aug.C, W, V))
    adm = model.admittance_system(*(np.array([ad[f"{k}{a}"] for a in "xyz"]) for k in "MDK"))
    gains = [co[n] for n in ("kxp", "kyp", "kzp", "kxd", "kyd", "kzd", "kphi", "ktheta", "kpsi")]
    K_xi, K_r = model.controller_gains(*gains, co["m"], co["g"], False, co["reference_rate"])

    u_names = list(model.INPUT_NAMES)
    sys_plant = control.ss(plant.A, plant.B, np.vstack([plant.C, np.eye(15)[:2]]), 0,
                           inputs=u_names + ["Fx", "Fy", "Fz"],
                           outputs=[f"y{i}" for i in range(6)] + ["x", "y"], name="plant")
    sys_est = control.ss(est.A, est.B, est.C, 0, inputs=u_names + [f"y{i}" for i in range(6)],
                         outputs=[f"xh{i}" for i in range(18)], name="estimator")
    # admittance inputs: X_d, Xd', Xd'' are zero; only the estimated force enters
    sys_adm = control.ss(adm.A, adm.B[:, 9:], adm.C, adm.D[:, 9:],
                         inputs=["xh15", "xh16", "xh17"], outputs=[f"r{i}" for i in range(9)], name="admittance")
    sys_ctrl = control.ss([], [], [], np.hstack([K_xi, K_r[:, :9]]),
                          inputs=[f"xh{i}" for i in range(15)] + [f"r{i}" for i in range(9)],
                          outputs=u_names, name="controller")
    return control.interconnect([sys_plant, sys_est, sys_adm, sys_ctrl],
                                inputs=["Fx", "Fy", "Fz"], outputs=["x", "y"])


def test_cosimulation_converges_to_the_continuous_loop_like_h(archive):
    overrides = {**QUIET, "admittance.switch_mode": model.SWITCH_ABSOLUTE, "admittance.threshold": 0.0,
                 "admittance.Kx": 0.9, "admittance.Ky": 0.9, "admittance.Kz": 0.9,
                 "human.amplitude_x": 3.0, "human.amplitude_y": 1.0, "human.t_start": 1.0, "human.t_end": 6.0}
    loop = continuous_loop(parameters_with(overrides))
    stop, grid = 10.0, 0.01
    # the exact continuous response to the piecewise-constant push, segment by segment
    t_all, y_all, x0 = [], [], np.zeros(loop.nstates)
    for t0, t1, F in [(0, 1, [0, 0, 0]), (1, 6, [3, 1, 0]), (6, stop, [0, 0, 0])]:
        T = np.linspace(t0, t1, int(round((t1 - t0) / grid)) + 1)
        response = control.forced_response(loop, T - t0, np.tile(np.array(F, float)[:, None], len(T)), X0=x0)
        x0 = response.states[:, -1]
        t_all.append(T[:-1])
        y_all.append(response.outputs[:, :-1])
    truth = np.hstack(y_all)
    errors = {}
    for h in (0.01, 0.005, 0.002, 0.001):
        r = simulate(archive, None, stop_time=stop, step_size=h, overrides=overrides, progress=False)
        every = int(round(grid / h))
        got = np.vstack([r["plant.x"][:-1:every], r["plant.y"][:-1:every]])
        errors[h] = np.abs(got - truth).max()
    # O(h): the error is proportional to the step
    ratios = [errors[h] / h for h in errors]
    assert max(ratios) / min(ratios) < 1.5, errors
    assert 7 < errors[0.01] / errors[0.001] < 14, errors


@pytest.mark.parametrize("name", EXPERIMENTS)
def test_native_loop_equals_the_pythonfmu_loop(quiet_runs, native_archive, name):
    """With the noise off: the native plant draws its noise from its own generator, not numpy's."""
    cosim, _ = quiet_runs[name]
    native = simulate(native_archive, name, overrides=QUIET, progress=False)
    assert native.names == cosim.names
    for signal in cosim.names:
        np.testing.assert_allclose(native[signal], cosim[signal], atol=1e-9, rtol=0, err_msg=signal)


@pytest.mark.skipif(DEFAULT_LOOP != "compiled", reason="the compiled loop was not built (no C compiler)")
@pytest.mark.parametrize("name", EXPERIMENTS)
def test_differential_python_loop_equals_the_compiled_loop_bit_for_bit(archive, quiet_runs, name):
    """The plain-Python master loop makes the compiled loop's calls in its order: the same doubles."""
    compiled, _ = quiet_runs[name]
    python = simulate(archive, name, overrides=QUIET, progress=False, loop="python")
    assert python.names == compiled.names
    np.testing.assert_array_equal(python.time, compiled.time)
    np.testing.assert_array_equal(python.data, compiled.data)


#: Changes that the native FMUs compute their matrices and gain for when initialisation ends.
CHANGED = {"plant.m": 2.6, "estimator.m": 2.6, "controller.m": 2.6, "admittance.Mx": 1.3, "admittance.My": 3.0,
           "admittance.Dx": 1.7, "admittance.Kx": 0.4, "admittance.Ky": 0.0, "estimator.W_force": 300.0}


@pytest.mark.parametrize("step", [1e-3, 2.5e-3])
def test_native_loop_equals_the_pythonfmu_loop_with_other_parameters_and_step(archive, native_archive, step):
    """fig7 with the mass, M, D, K, a covariance and the step changed: the native FMUs recompute
    the discretisation and the Kalman gain in C, the pythonfmu ones with scipy."""
    changed = {**QUIET, **CHANGED}
    python = simulate(archive, "fig7-force-k09", overrides=changed, step_size=step, progress=False)
    native = simulate(native_archive, "fig7-force-k09", overrides=changed, step_size=step, progress=False)
    np.testing.assert_array_equal(native.time, python.time)
    for signal in python.names:
        np.testing.assert_allclose(native[signal], python[signal], atol=1e-9, rtol=0, err_msg=signal)


# -- loading: an archive is unpacked once per content ---------------------------------------

def test_an_archive_is_unpacked_and_checked_once_per_content(archive, tmp_path, monkeypatch):
    """The second load reuses the copy in the cache; a changed archive, or a copy cut short, is unpacked anew;
    the cache keeps the most recently used copies."""
    from quadcosim.orchestrator.engine import loading

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    unpackings = []
    real_extract = loading.extract_archive
    monkeypatch.setattr(loading, "extract_archive", lambda a, d: unpackings.append(a) or real_extract(a, d))
    first = simulate(archive, "fig7-force-k09", stop_time=0.01, progress=False)
    again = simulate(archive, "fig7-force-k09", stop_time=0.01, progress=False)
    assert len(unpackings) == 1 and np.array_equal(first.data, again.data)
    copies = list((tmp_path / "cache" / "quadcosim" / "unpacked").iterdir())
    assert len(copies) == 1
    (copies[0] / "unpacked-by-quadcosim").unlink()  # as a copy that was never finished
    simulate(archive, "fig7-force-k09", stop_time=0.01, progress=False)
    assert len(unpackings) == 2
    for k in range(loading.KEPT_UNPACKED + 1):  # changed archives: another entry each
        changed = tmp_path / f"changed-{k}.ssp"
        shutil.copy(archive, changed)
        with zipfile.ZipFile(changed, "a") as zf:
            zf.writestr("resources/note.txt", f"copy {k}")
        with loading.load(changed) as loaded:
            assert loaded.folder.is_relative_to(tmp_path / "cache")
    assert len(unpackings) == loading.KEPT_UNPACKED + 3
    kept = list((tmp_path / "cache" / "quadcosim" / "unpacked").iterdir())
    assert len(kept) == loading.KEPT_UNPACKED
