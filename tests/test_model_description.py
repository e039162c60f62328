"""The FMI model descriptions that both builds write (fmus/model_description.py), read by fmpy and held to the
standard's rules and to the declarations."""

from __future__ import annotations

import hashlib
import pickle
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import UNDER_TEST
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from quadcosim.fmus import model, shim
from quadcosim.fmus.build import build_fmu, build_fmus
from quadcosim.orchestrator.engine.component import Component, ComponentError
from quadcosim.orchestrator.engine.loading import open_component

STATES = list(model.STATE_NAMES)
PLANT = model.VEHICLE

@pytest.mark.parametrize("component", UNDER_TEST)
def test_fmpy_validate_finds_no_problem(fmu_paths, component):
    assert validate_fmu(str(fmu_paths[component])) == []


@pytest.mark.parametrize("component", UNDER_TEST)
def test_model_description_is_complete(open_fmu, component):
    c = open_fmu(component, initialize=False)
    md = c.description
    allowed = {"m", "m/s", "m/s2", "m2", "rad", "rad/s", "rad/s2", "rad2", "N", "N/s", "N.m", "N.m/s", "kg",
               "kg.m2", "s", "1", "N.s/m", "N/m", "1/s", "1/s2"}
    for v in md.modelVariables:
        assert v.description, v.name
        if v.type == "Real":
            assert v.unit in allowed, v.name
    assert md.defaultExperiment is not None and float(md.defaultExperiment.stepSize) == 1e-3
    assert md.coSimulation.canGetAndSetFMUstate
    outputs = {v.name for v in md.modelVariables if v.causality == "output"}
    assert {u.variable.name for u in md.outputs} == outputs
    # a native FMU's continuous states and their derivatives (Model Exchange) are initial unknowns too
    derivatives = {u.variable.name for u in md.derivatives}
    states = {u.variable.derivative.name for u in md.derivatives}
    assert {u.variable.name for u in md.initialUnknowns} == outputs | states | derivatives
    assert all(u.dependencies is not None for u in md.outputs + md.initialUnknowns
               if u.variable.name not in derivatives)  # a derivative depends on every known


def test_declared_feed_through_matches_behaviour(open_fmu):
    """An output changes with an input, before any step, exactly when it declares the dependency."""
    for component in ("admittance", "controller", "plant", "estimator", "first_order_lag"):
        c = open_fmu(component, name=f"{component}_ft")
        md = c.description
        inputs = [v for v in md.modelVariables if v.causality == "input"]
        for unknown in md.outputs:
            declared = {d.name for d in unknown.dependencies}
            before = c.get([unknown.variable.name])[0]
            for v in inputs:
                start = float(v.start)
                c.set({v.name: start + 1.0})
                changed = c.get([unknown.variable.name])[0] != before
                c.set({v.name: start})
                if changed:
                    assert v.name in declared, (component, unknown.variable.name, v.name)
        if component in ("plant", "estimator"):
            assert all(not u.dependencies for u in md.outputs)


def test_serialized_state_restores_a_step(open_fmu):
    plant = open_fmu("plant", {"seed": 5})
    plant.set({"Fx": 1.0})
    plant.step(0.0, 0.01)
    blob = plant.fmu.serializeFMUstate(plant.get_state())
    plant.step(0.01, 0.01)
    after = plant.get(["x", "meas_x"])
    plant.set_state(plant.fmu.deSerializeFMUstate(blob))
    plant.step(0.01, 0.01)
    assert plant.get(["x", "meas_x"]) == after


class _CreatesAFile:
    """Unpickling this runs Path.touch: a state loader that unpickles would create the file."""

    def __init__(self, path):
        self.path = path

    def __reduce__(self):
        return (type(self.path).touch, (self.path,))


def _deserialize_refused(c: Component, data: bytes) -> ComponentError:
    with pytest.raises(FMICallException) as error:
        c.fmu.deSerializeFMUstate(data)
    assert error.value.status == 3  # fmi2Error, not fmi2Fatal
    return error.value


def test_serialized_state_is_plain_data_that_cannot_run_code(open_fmu, tmp_path):
    plant = open_fmu("plant")
    before = plant.get_state()
    target = tmp_path / "created-by-unpickling"
    _deserialize_refused(plant, pickle.dumps(_CreatesAFile(target)))
    assert not target.exists()
    plant.set_state(before)  # FMI 2.0's way back from an error, which left the instance terminated
    plant.step(0.0, 0.01)


@pytest.mark.parametrize("damage", ["other FMU", "truncated", "corrupt", "empty"])
def test_serialized_state_of_another_fmu_or_damaged_is_refused(open_fmu, damage):
    plant, human = open_fmu("plant"), open_fmu("human")
    mine = plant.fmu.serializeFMUstate(plant.get_state())
    data = {"other FMU": human.fmu.serializeFMUstate(human.get_state()), "truncated": mine[:len(mine) // 2],
            "corrupt": mine[:-40] + b"\xff" * 40, "empty": b""}[damage]
    messages = [m for _, m in plant.messages]
    _deserialize_refused(plant, data)
    assert len(plant.messages) > len(messages)  # with a message saying why
    plant.set_state(plant.fmu.deSerializeFMUstate(mine))  # its own is still taken


def test_in_memory_state_of_another_fmu_is_refused(open_fmu):
    plant, human = open_fmu("plant"), open_fmu("human")
    with pytest.raises(ComponentError, match="fmi2SetFMUstate") as error:
        plant.set_state(human.get_state())
    assert error.value.status == 3 and "state" in str(error.value)
    plant.set_state(plant.get_state())


def test_two_builds_of_one_fmu_in_one_process_each_run_their_own_code(fmu_paths, tmp_path):
    """pythonfmu imports an FMU's slave module by its name, and a process keeps the first module of a name: a
    build whose source differs (here by a parameter) must not run another build's class."""
    source = (Path(model.__file__).parent / "plant.py").read_text()
    changed = source + ("\nfrom .interface import real  # noqa: E402\n\n"
                        "Plant.interface = Plant.interface.extended('Plant', 'changed', [real('marker', 4.0, '1', "
                        "'A parameter of this build alone')])\n")
    (tmp_path / "plant.py").write_text(changed)
    other = build_fmu(tmp_path / "plant.py", tmp_path / "built" / "plant.fmu")
    with open_component(fmu_paths["plant"], "first") as first, open_component(other, "second") as second:
        for component in (first, second):
            component.setup(0.0)
            component.exit_initialization()
        assert "marker" not in first.variables and second.get(["marker"]) == [4.0]


def test_the_committed_shim_is_compiled_from_the_current_sources():
    """The committed binary carries the digest of the sources it was compiled from (``python -m
    quadcosim.fmus.shim`` recompiles it): an edit of the shim's C or of the protocol it shares with slave.py
    that was not recompiled fails here."""
    digest = hashlib.sha1(b"".join(path.read_bytes() for path in shim.SOURCES)).hexdigest()
    assert f"quadcosim shim source {digest}".encode() in shim.BINARY.read_bytes()


def test_a_shim_compiled_from_the_source_returns_fmi2error_for_refusals(tmp_path):
    """Recompile the shim and rebuild the FMUs with it: refusals still return fmi2Error."""
    if shutil.which("cc") is None:
        pytest.skip("no C compiler")
    fresh = shim.compile_shim(tmp_path / "status_shim.so")
    paths = build_fmus(tmp_path / "fmus", shim_binary=fresh)
    with open_component(paths["plant"], "plant") as plant:
        plant.setup(0.0, parameters={"m": -1.0})
        with pytest.raises(ComponentError) as error:
            plant.exit_initialization()
        assert error.value.status == 3 and "parameter m = -1.0" in str(error.value)


def test_a_python_host_exits_cleanly_after_using_the_fmus(fmu_paths, tmp_path):
    """pythonfmu's library frees a static twice at process exit; the shim must prevent it."""
    script = tmp_path / "host.py"
    script.write_text(
        "import sys\n"
        "from quadcosim.orchestrator.engine.loading import open_component\n"
        "c = open_component(sys.argv[1], 'plant')\n"
        "c.setup(0.0)\n"
        "c.exit_initialization()\n"
        "c.step(0.0, 0.001)\n"
        "if sys.argv[2] == 'close':\n"
        "    c.close()\n")
    for mode in ("close", "keep") * 4:
        process = subprocess.run([sys.executable, str(script), str(fmu_paths["plant"]), mode],
                                 capture_output=True, text=True, timeout=120)
        assert process.returncode == 0, (mode, process.returncode, process.stderr[-500:])


CYCLES_PROBE = """
import gc, re, sys
from quadcosim.orchestrator.engine.component import Component
from quadcosim.orchestrator.engine.loading import open_component

def cycle():
    with open_component(sys.argv[1], "vehicle") as vehicle:
        vehicle.setup(0.0)
        vehicle.exit_initialization()
        vehicle.step(0.0, 1e-3)

def census():
    gc.collect()
    classes = sum(isinstance(o, type) and o.__name__ == sys.argv[2] for o in gc.get_objects())
    with open("/proc/self/maps") as maps:
        libraries = len(set(re.findall(r"\\S*pythonfmu-export\\.so", maps.read())))
    return {"slave classes": classes, "sys.path entries": len(sys.path), "pythonfmu libraries loaded": libraries}

cycle()
before = census()
for _ in range(20):
    cycle()
print(before, census(), sep="\\n")
"""


@pytest.mark.parametrize("fmu, class_name", [("plant", "Plant"), ("plant_nonlinear", "PlantNonlinear")])
def test_instantiate_and_free_cycles_leave_no_class_path_entry_or_library_behind(fmu_paths, fmu, class_name):
    """Twenty instances, each unpacked, instantiated, stepped and freed, leave the process as one did.

    pythonfmu executes the FMU's entry script on every fmi2Instantiate (a class made anew each time would stay
    for good), puts the resources folder on sys.path each time, and its library, which the shim loads, would
    stay loaded after the shim is unloaded with the instance."""
    process = subprocess.run([sys.executable, "-c", CYCLES_PROBE, str(fmu_paths[fmu]), class_name],
                             capture_output=True, text=True, timeout=300)
    assert process.returncode == 0, process.stderr[-2000:]
    before, after = process.stdout.splitlines()
    assert after == before


def test_fmus_run_their_own_code_beside_another_fmus_package(fmu_paths, tmp_path):
    """The FMUs carry a private copy of the package; a host's unrelated ``fmus`` does not shadow it."""
    script = tmp_path / "host.py"
    script.write_text(
        "import sys, types\n"
        "sys.modules['fmus'] = types.ModuleType('fmus')  # an unrelated package of that name\n"
        "from quadcosim.orchestrator.engine.loading import open_component\n"
        "c = open_component(sys.argv[1], 'plant')\n"
        "c.setup(0.0, parameters={'noise_variance_position': 0.0})\n"
        "c.exit_initialization()\n"
        "c.set({'Fx': 2.0})\n"
        "c.step(0.0, 1.0)\n"
        "print(c.get(['x'])[0])\n"
        "c.close()\n")
    process = subprocess.run([sys.executable, str(script), str(fmu_paths["plant"])], capture_output=True,
                             text=True, timeout=120)
    assert process.returncode == 0, process.stderr[-800:]
    assert float(process.stdout) == pytest.approx(0.5 * (2.0 / 2.0) * 1.0**2, rel=1e-9)  # x = F t^2 / (2 m)
