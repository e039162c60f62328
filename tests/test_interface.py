"""The declared interfaces (``fmus/interface.py``, ``fmus/declarations.py``): their checks, and the model
description written from them, against the FMI 2.0 schema."""

from __future__ import annotations

from xml.etree.ElementTree import tostring

import pytest
from fmpy import read_model_description

from quadcosim.fmus import FMUS
from quadcosim.fmus.declarations import INTERFACES
from quadcosim.fmus.interface import Interface, ParameterError, Variable, integer, output, real
from quadcosim.fmus.model_description import model_description


@pytest.mark.parametrize("fmu", sorted(FMUS))
def test_each_declared_model_description_is_valid_fmi_2(fmu, tmp_path):
    """fmpy's reader checks the XML against the FMI 2.0 schema, then its variables and structure."""
    path = tmp_path / "modelDescription.xml"
    path.write_bytes(tostring(model_description(INTERFACES[fmu], guid="{00000000-0000-0000-0000-000000000000}",
                                                generation_tool="test", needs_execution_tool=False)))
    md = read_model_description(str(path), validate=True)
    declared = INTERFACES[fmu].variables
    assert [(v.name, v.valueReference, v.causality) for v in md.modelVariables] == [
        (v.name, vr, v.causality) for vr, v in enumerate(declared)]


def test_declarations_that_cannot_be_true_are_refused():
    with pytest.raises(ValueError, match="unit 'furlong'"):
        real("m", 1.0, "furlong", "a mass")
    with pytest.raises(ValueError, match="rule '< 0'"):
        real("m", 1.0, "kg", "a mass", "< 0")
    with pytest.raises(ValueError, match=r"choices \(1, 2\) of mode must be 0, 1, \.\.\. n - 1"):
        integer("mode", 1, "a mode", choices=(1, 2))
    with pytest.raises(ValueError, match="declares a variable twice"):
        Interface("Twice", "", [real("k", 1.0, "1", "k"), real("k", 2.0, "1", "k")])
    with pytest.raises(ValueError, match=r"Loose\.y depends on undeclared \['u'\]"):
        Interface("Loose", "", [output("y", "m", "y", depends=("u",))])
    with pytest.raises(ValueError, match="ordered pair"):
        Interface("Unordered", "", [real("a", 0.0, "s", "a"), output("b", "s", "b")], ordered=(("a", "b"),))


def test_parameter_values_are_checked_by_their_rules_choices_and_order():
    human = INTERFACES["human"]
    values = human.start_values()
    human.validate(values)
    with pytest.raises(ParameterError, match=r"parameter t_end = -1\.0 is refused: it must be >= t_start = 0\.0"):
        human.validate({**values, "t_end": -1.0})
    admittance = INTERFACES["admittance"]
    with pytest.raises(ParameterError, match=r"parameter Mx = 0\.0 is refused: it must be > 0"):
        admittance.check("Mx", 0.0)
    with pytest.raises(ParameterError, match=r"switch_mode = 3 is refused: it must be one of \(0, 1, 2\)"):
        admittance.check("switch_mode", 3)
    admittance.check("bypass", True)  # a Boolean has no rule


def test_the_vehicle_is_declared_once_for_the_plant_the_filter_and_the_controller():
    starts = {fmu: INTERFACES[fmu].start_values() for fmu in ("plant", "estimator", "controller")}
    for name in ("m", "g"):
        assert len({starts[fmu][name] for fmu in starts}) == 1
    for name in ("Ix", "Iy", "Iz", "T1", "T2"):
        assert starts["plant"][name] == starts["estimator"][name]
    assert isinstance(INTERFACES["plant"]["m"], Variable)
