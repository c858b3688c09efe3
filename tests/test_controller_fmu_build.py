"""The PD controller FMUs of tests/support/controller_fmus.py: built, valid, and doing what they declare under fmpy."""

import contextlib
import ctypes
import math
import random
import re
import zipfile

import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from scara_cosim.control.laws import pd_law as project_pd_law
from scara_cosim.model.controller_interface import CONTROLLER_INPUT_NAMES, CONTROLLER_OUTPUT_NAMES
from scara_cosim.model.trajectory import COLUMNS
from support import controller_fmus as cf
from support import fmu_util
from support.fmi_functions import FMI2_FUNCTIONS, FMI3_FUNCTIONS

BY_VERSION = pytest.mark.parametrize("fmi_version", cf.FMI_VERSIONS, ids=["fmi2", "fmi3"])
EVERY_VARIANT = pytest.mark.parametrize("variant", list(cf.VARIANTS))
# the variants that instantiate, and of them those whose outputs follow the current inputs
INSTANTIATING = pytest.mark.parametrize("variant", ["feedthrough", "delayed", "nostate"])
FEEDTHROUGH = pytest.mark.parametrize("variant", ["feedthrough", "nostate"])
WITH_STATE = pytest.mark.parametrize("variant", ["feedthrough", "delayed"])
GAINS = {"kp1": 37.3, "kp2": 41.9, "kv1": 9.7, "kv2": 10.3}
H = 0.25  # every communication point k * H is exact in binary


def _samples(n=12, seed=20240611):
    """Inputs with full mantissas, so a product or sum in another order would show."""
    rng = random.Random(seed)
    return [{name: rng.uniform(-3.0, 3.0) for name in cf.INPUTS} for _ in range(n)]


@contextlib.contextmanager
def _instance(controller_fmus, variant, fmi_version, start=None):
    files = fmu_util.open_fmu(str(controller_fmus(variant, fmi_version)))
    recorder = fmu_util.Recorder()
    fmu = fmu_util.instantiate(files, start_values=start, recorder=recorder)
    try:
        yield fmu, files, recorder
    finally:
        fmu_util.free_instance(fmu)


def _set(fmu, files, values):
    fmu.setReal([files.vr[name] for name in values], [float(v) for v in values.values()])


def _tau(fmu, files):
    return tuple(fmu.getReal([files.vr[name] for name in cf.OUTPUTS]))


def test_the_table_declares_names_of_the_controller_interface():
    assert set(cf.INPUTS) <= set(CONTROLLER_INPUT_NAMES)
    assert cf.OUTPUTS == CONTROLLER_OUTPUT_NAMES
    assert cf.PARAMETERS == ("kp1", "kp2", "kv1", "kv2", "fail_at", "nan_at")
    assert all(set(inputs) <= set(cf.INPUTS) for inputs in cf.DEPENDENCIES.values())


def test_the_c_core_numbers_the_variables_as_the_table_does():
    header = (cf.SOURCES / "pd_core.h").read_text(encoding="utf-8")
    body = re.search(r"enum \{(.*?)PD_NVR", header, re.S).group(1)
    names = [n.strip()[3:].lower() for n in body.split(",") if n.strip()]
    # the variants "logged" and "switches" declare the last ones too
    every = (*cf.VARIABLES, *cf.LOGGED, *cf.SWITCHES)
    assert names == [cf.TIME.name] + [v.name for v in every]
    assert [v.vr for v in every] == list(range(1, len(every) + 1))


def test_the_python_law_is_the_projects_pd_law_bit_for_bit():
    for sample in _samples():
        y = [sample[name] for name in ("q1", "q2", "qd1", "qd2")] + [0.0, 0.0]
        r = [sample.get(name, 0.0) for name in COLUMNS]
        p = tuple(GAINS[name] for name in ("kp1", "kp2", "kv1", "kv2"))
        assert cf.pd_law({**sample, **GAINS}) == tuple(project_pd_law(0.0, (), y, r, p, None))


@BY_VERSION
@EVERY_VARIANT
def test_every_variant_builds_and_passes_fmpys_validation(controller_fmus, variant, fmi_version):
    fmu = controller_fmus(variant, fmi_version)
    assert validate_fmu(str(fmu)) == []
    identifier = cf.model_identifier(variant, fmi_version)
    platform = "linux64" if fmi_version == 2 else "x86_64-linux"
    with zipfile.ZipFile(fmu) as zf:
        assert f"binaries/{platform}/{identifier}.so" in zf.namelist()
    md = read_model_description(str(fmu))
    assert (md.fmiVersion, md.modelName) == (f"{fmi_version}.0", "PDController")
    assert md.coSimulation.modelIdentifier == identifier and md.modelExchange is None
    assert md.guid == cf.instantiation_token(variant, fmi_version)


def test_every_variant_has_a_model_identifier_and_token_of_its_own():
    keys = [(v, n) for v in cf.VARIANTS for n in cf.FMI_VERSIONS]
    assert len({cf.model_identifier(*key) for key in keys}) == len(keys)
    assert len({cf.instantiation_token(*key) for key in keys}) == len(keys)


@BY_VERSION
@EVERY_VARIANT
def test_the_binary_exports_every_function_of_its_fmi_version(controller_fmus, variant,
                                                              fmi_version):
    files = fmu_util.open_fmu(str(controller_fmus(variant, fmi_version)))
    platform = "linux64" if fmi_version == 2 else "x86_64-linux"
    identifier = files.md.coSimulation.modelIdentifier
    library = ctypes.CDLL(f"{files.unzipdir}/binaries/{platform}/{identifier}.so")
    functions = FMI2_FUNCTIONS if fmi_version == 2 else FMI3_FUNCTIONS
    assert sorted(name for name in functions if not hasattr(library, name)) == []


@BY_VERSION
@EVERY_VARIANT
def test_the_description_declares_the_variables_and_dependencies_of_the_variant(
        controller_fmus, variant, fmi_version):
    md = read_model_description(str(controller_fmus(variant, fmi_version)))
    kinds = {v.name: (v.causality, v.variability, v.type) for v in md.modelVariables}
    real = "Real" if fmi_version == 2 else "Float64"
    assert {n: kinds[n] for n in cf.INPUTS} == {n: ("input", "continuous", real)
                                                 for n in cf.INPUTS}
    assert {n: kinds[n] for n in cf.OUTPUTS} == {n: ("output", "continuous", real)
                                                  for n in cf.OUTPUTS}
    assert {n: kinds[n] for n in cf.PARAMETERS} == {n: ("parameter", "tunable", real)
                                                     for n in cf.PARAMETERS}
    extra = cf.LOGGED if variant == "logged" else ()  # its own, and only its own
    assert {v.name: kinds.get(v.name) for v in cf.LOGGED} == {
        v.name: (v.causality, "continuous", real) if v in extra else None for v in cf.LOGGED}
    outputs = cf.OUTPUTS + tuple(v.name for v in extra if v.causality == "output")
    dependencies = {o.variable.name: [d.name for d in o.dependencies] for o in md.outputs}
    if cf.VARIANTS[variant].feedthrough:
        every = {**cf.DEPENDENCIES, **cf.LOGGED_DEPENDENCIES}
        assert dependencies == {o: list(every[o]) for o in outputs}
    else:
        assert dependencies == {"tau1": [], "tau2": []}
    assert md.coSimulation.canGetAndSetFMUstate is cf.VARIANTS[variant].can_get_set_state


@BY_VERSION
@INSTANTIATING
def test_the_variables_start_at_their_declared_start_values(controller_fmus, variant,
                                                            fmi_version):
    with _instance(controller_fmus, variant, fmi_version) as (fmu, files, _):
        names = list(cf.START)
        declared = {n: float(files.variables[n].start) for n in names}
        assert declared == cf.START
        assert dict(zip(names, fmu.getReal([files.vr[n] for n in names]))) == cf.START


@BY_VERSION
@FEEDTHROUGH
def test_feedthrough_outputs_are_the_law_of_the_inputs_just_set(controller_fmus, variant,
                                                               fmi_version):
    with _instance(controller_fmus, variant, fmi_version, start=GAINS) as (fmu, files, _):
        assert _tau(fmu, files) == (0.0, 0.0)
        for k, sample in enumerate(_samples()):
            _set(fmu, files, sample)
            assert _tau(fmu, files) == cf.pd_law({**sample, **GAINS})
            fmu.doStep(currentCommunicationPoint=k * H, communicationStepSize=H)
            assert _tau(fmu, files) == cf.pd_law({**sample, **GAINS})


@BY_VERSION
def test_feedthrough_outputs_follow_gains_set_after_initialisation(controller_fmus,
                                                                  fmi_version):
    sample = _samples(1)[0]
    with _instance(controller_fmus, "feedthrough", fmi_version) as (fmu, files, _):
        _set(fmu, files, sample)
        assert _tau(fmu, files) == cf.pd_law(sample)
        _set(fmu, files, GAINS)
        assert _tau(fmu, files) == cf.pd_law({**sample, **GAINS})


@BY_VERSION
def test_delayed_outputs_are_the_law_of_the_inputs_before_the_last_step(controller_fmus,
                                                                       fmi_version):
    with _instance(controller_fmus, "delayed", fmi_version, start=GAINS) as (fmu, files, _):
        expected = (0.0, 0.0)
        for k, sample in enumerate(_samples()):
            _set(fmu, files, sample)
            assert _tau(fmu, files) == expected  # 0 before the first doStep
            fmu.doStep(currentCommunicationPoint=k * H, communicationStepSize=H)
            expected = cf.pd_law({**sample, **GAINS})
            assert _tau(fmu, files) == expected


@BY_VERSION
@INSTANTIATING
def test_fail_at_makes_do_step_fail_and_say_why(controller_fmus, variant, fmi_version):
    with _instance(controller_fmus, variant, fmi_version,
                   start={"fail_at": 2 * H}) as (fmu, files, recorder):
        fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=H)
        fmu.doStep(currentCommunicationPoint=H, communicationStepSize=H)
        assert recorder.messages == []
        with pytest.raises(FMICallException):
            fmu.doStep(currentCommunicationPoint=2 * H, communicationStepSize=H)
        assert "doStep failed at t=0.5" in recorder.text()


@BY_VERSION
@INSTANTIATING
def test_nan_at_makes_the_outputs_nan_from_then_on(controller_fmus, variant, fmi_version):
    sample = _samples(1)[0]
    with _instance(controller_fmus, variant, fmi_version,
                   start={"nan_at": 2 * H}) as (fmu, files, _):
        _set(fmu, files, sample)
        for k in range(2):
            assert not any(math.isnan(tau) for tau in _tau(fmu, files))
            fmu.doStep(currentCommunicationPoint=k * H, communicationStepSize=H)
        for k in range(2, 4):
            assert all(math.isnan(tau) for tau in _tau(fmu, files))
            fmu.doStep(currentCommunicationPoint=k * H, communicationStepSize=H)


@BY_VERSION
def test_noinstance_fails_to_instantiate_and_says_why(controller_fmus, fmi_version):
    files = fmu_util.open_fmu(str(controller_fmus("noinstance", fmi_version)))
    recorder = fmu_util.Recorder()
    fmu_util.expect_no_instance(lambda: fmu_util.instantiate(files, recorder=recorder))
    assert "noinstance" in recorder.text()


@BY_VERSION
def test_an_instantiation_token_of_another_fmu_is_refused(controller_fmus, fmi_version):
    fmu = controller_fmus("feedthrough", fmi_version)
    files = fmu_util.FmuFiles(cf.edited_description(
        fmu, fmu.parent / "wrong_token", lambda text: text.replace(
            cf.instantiation_token("feedthrough", fmi_version),
            cf.instantiation_token("delayed", fmi_version))))
    recorder = fmu_util.Recorder()
    fmu_util.expect_no_instance(lambda: fmu_util.instantiate(files, recorder=recorder))
    assert "does not match" in recorder.text()


@BY_VERSION
@WITH_STATE
def test_setting_a_saved_fmu_state_restores_the_outputs_exactly(controller_fmus, variant,
                                                               fmi_version):
    first, second = _samples(2)
    with _instance(controller_fmus, variant, fmi_version, start=GAINS) as (fmu, files, _):
        _set(fmu, files, first)
        fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=H)
        saved, outputs = fmu.getFMUstate(), _tau(fmu, files)
        _set(fmu, files, second)
        fmu.doStep(currentCommunicationPoint=H, communicationStepSize=H)
        assert _tau(fmu, files) != outputs
        fmu.setFMUstate(saved)
        assert _tau(fmu, files) == outputs
        assert fmu.getReal([files.vr[n] for n in cf.INPUTS]) == [first[n] for n in cf.INPUTS]
        fmu.doStep(currentCommunicationPoint=H, communicationStepSize=H)  # from H again
        fmu.freeFMUstate(saved)


@BY_VERSION
def test_nostate_refuses_to_get_its_fmu_state(controller_fmus, fmi_version):
    with _instance(controller_fmus, "nostate", fmi_version) as (fmu, files, recorder):
        with pytest.raises(FMICallException):
            fmu.getFMUstate()
        assert "not supported" in recorder.text()


def test_an_edited_copy_changes_the_description_only(controller_fmus, tmp_path):
    fmu = controller_fmus("feedthrough", 2)
    copy = cf.edited_description(fmu, tmp_path, lambda text: text.replace('"q1"', '"q1_x"'))
    assert copy == tmp_path / fmu.name
    names = [v.name for v in read_model_description(str(copy)).modelVariables]
    assert "q1_x" in names and "q1" not in names
    with zipfile.ZipFile(fmu) as a, zipfile.ZipFile(copy) as b:
        assert a.namelist() == b.namelist()
        assert all(a.read(n) == b.read(n) for n in a.namelist() if n != "modelDescription.xml")
    # the copy's validation still runs: an edit can make the description invalid
    broken = cf.edited_description(fmu, tmp_path, lambda text: text.replace(
        'causality="output"', 'causality="parameter"', 1), name="tau1_parameter.fmu")
    assert validate_fmu(str(broken)) != []


def test_an_edit_that_changes_nothing_or_overwrites_the_fmu_is_refused(controller_fmus):
    fmu = controller_fmus("feedthrough", 3)
    with pytest.raises(ValueError, match="unchanged"):
        cf.edited_description(fmu, fmu.parent / "same", lambda text: text)
    with pytest.raises(ValueError, match="overwrite"):
        cf.edited_description(fmu, fmu.parent, lambda text: text + " ")


def test_an_unknown_variant_or_version_is_refused(tmp_path):
    with pytest.raises(ValueError, match="unknown variant"):
        cf.build_controller_fmu(tmp_path, "fast")
    with pytest.raises(ValueError, match="fmi_version"):
        cf.build_controller_fmu(tmp_path, "feedthrough", 1)
