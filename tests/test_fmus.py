"""What every FMU of the project guarantees, checked on each of the four."""

import math
import subprocess
import zipfile

import pytest
from fmpy.validation import validate_fmu

from conftest import MODELS, expect_failure, fmu_path

pytestmark = pytest.mark.parametrize("model", MODELS)

# Away from singular points (J(0) ignores a pure x force), with a delay the test runs past.
GENERIC = {"TwoLinkArm": {"q0_1": 0.3, "q0_2": 0.4}, "TransportDelay": {"delay": 0.01}}


def test_validates_without_problems(model):
    assert validate_fmu(str(fmu_path(model))) == []


def test_exports_exactly_the_34_fmi2_functions(model, tmp_path):
    binary = f"binaries/linux64/{model}.so"
    with zipfile.ZipFile(fmu_path(model)) as z:
        z.extract(binary, tmp_path)
    out = subprocess.run(["nm", "-D", "--defined-only", tmp_path / binary],
                         capture_output=True, text=True, check=True).stdout
    symbols = sorted(line.split()[-1] for line in out.splitlines() if line.strip())
    assert len(symbols) == 34 and all(s.startswith("fmi2") for s in symbols), symbols


def test_model_structure_declares_the_true_dependencies(model, slave_of):
    """Direct feedthrough, measured: over a step of 1 ns an output that depends on an input
    moves with it by O(1), one that does not (reported at the step's end) by O(h) at most.
    Perturbing each input alone must move exactly the outputs whose dependencies name it.
    The probe starts 20 ms in, past the 10 ms delay, so the delay's output comes from samples."""
    slave = slave_of(model)
    slave.start(**GENERIC.get(model, {}))
    description = slave.description
    declared = {u.variable.name: {d.name for d in (u.dependencies or [])} for u in description.outputs}
    inputs = [v.name for v in description.modelVariables if v.causality == "input"]
    base = {n: 0.1 * (i + 1) for i, n in enumerate(inputs)}
    slave.fmu.setReal([slave.vr[n] for n in base], list(base.values()))
    for k in range(20):
        slave.fmu.doStep(k * 1e-3, 1e-3)
    state = slave.fmu.getFMUstate()
    delta, h = 0.37, 1e-9

    def outputs_with(values):
        slave.fmu.setFMUstate(state)
        for n, value in values.items():
            slave.fmu.setReal([slave.vr[n]], [value])
        slave.fmu.doStep(0.02, h)
        getter = {"Real": slave.fmu.getReal, "Integer": slave.fmu.getInteger, "Boolean": slave.fmu.getBoolean}
        return {o: getter[slave.types[o]]([slave.vr[o]])[0] for o in declared}

    reference = outputs_with(base)
    for name in inputs:
        changed = outputs_with({**base, name: base[name] + delta})
        for output, value in changed.items():
            moved = abs(value - reference[output])
            if name in declared[output]:
                assert moved > 1e-3 * delta, f"{output} is declared to depend on {name} but does not"
            else:
                assert moved < 1e-6 * delta, f"{output} moves with {name} ({moved:.3g}) but declares no dependency"
    slave.fmu.freeFMUstate(state)


def test_refuses_bad_calls_and_lives_on(model, slave_of):
    slave = slave_of(model)
    expect_failure(slave, lambda: slave.fmu.doStep(0.0, 1e-3), "fmi2DoStep", "not allowed", "instantiated")
    expect_failure(slave, slave.fmu.exitInitializationMode, "fmi2ExitInitializationMode", "not allowed")
    slave.start()
    expect_failure(slave, lambda: slave.fmu.getReal([10_000]), "value reference 10000")
    parameter = next(v for v in slave.description.modelVariables if v.causality == "parameter" and v.type == "Real")
    expect_failure(slave, lambda: slave.fmu.setReal([parameter.valueReference], [1.0]), parameter.name, "cannot be set")
    expect_failure(slave, lambda: slave.fmu.enterInitializationMode(), "not allowed", "stepComplete")
    inputs = [v for v in slave.description.modelVariables if v.causality == "input"]
    if inputs:
        expect_failure(slave, lambda: slave.fmu.setReal([inputs[0].valueReference], [math.nan]),
                       inputs[0].name, "finite")
    slave.fmu.doStep(0.0, 1e-3)
    slave.fmu.terminate()
    expect_failure(slave, lambda: slave.fmu.doStep(1e-3, 1e-3), "not allowed", "terminated")


def test_serialized_state_restores_in_a_fresh_instance(model, slave_of):
    slave = slave_of(model)
    slave.start()
    outputs = [v.valueReference for v in slave.description.modelVariables
               if v.causality == "output" and v.type == "Real"]
    for k in range(30):
        slave.fmu.doStep(k * 1e-3, 1e-3)
    blob = slave.fmu.serializeFMUstate(slave.fmu.getFMUstate())
    expected = []
    for k in range(30, 60):
        slave.fmu.doStep(k * 1e-3, 1e-3)
        expected.append(slave.fmu.getReal(outputs))
    other = slave_of(model, name="other")
    other.start()
    other.fmu.setFMUstate(other.fmu.deSerializeFMUstate(blob))
    got = []
    for k in range(30, 60):
        other.fmu.doStep(k * 1e-3, 1e-3)
        got.append(other.fmu.getReal(outputs))
    assert got == expected
    expect_failure(other, lambda: other.fmu.deSerializeFMUstate(blob[:-3] + b"xyz" if len(blob) > 20 else b"junk"),
                   "fmi2DeSerializeFMUstate")
