"""FMUs made by other tools load and run in our master: a pythonfmu arm and an FMPy container."""

import numpy as np
from attrs import evolve
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.container_fmu.cli import create_container_fmu
from fmpy.container_fmu.config import Component, Configuration, Connection
from fmpy.model_description import CoSimulation, DefaultExperiment, ModelDescription, ModelVariable
from fmpy.util import read_csv

from conftest import cosim, fmu_path, python_env


def test_the_pythonfmu_arm_runs_in_our_master_like_ours(python_arm, tmp_path):
    args = ["--stop", "3", "--step", "0.001", "--out", tmp_path]
    cosim("run", python_arm, *args, "--param", "PyTwoLinkArm.q0[1]=0.5", "--param", "PyTwoLinkArm.qd0[2]=1",
          "--no-feedthrough", "PyTwoLinkArm", env=python_env())
    cosim("run", fmu_path("TwoLinkArm"), *args, "--param", "TwoLinkArm.q0[1]=0.5", "--param", "TwoLinkArm.qd0[2]=1")
    theirs, ours = read_csv(tmp_path / "PyTwoLinkArm.csv"), read_csv(tmp_path / "TwoLinkArm.csv")
    assert len(theirs) == len(ours) == 3001 and ours["time"][-1] == 3.0
    for k in (1, 2):
        # Both integrate the same equations with RK4 (8 vs 1 sub-steps per millisecond).
        assert np.max(np.abs(theirs[f"PyTwoLinkArm.q[{k}]"] - ours[f"TwoLinkArm.q[{k}]"])) < 1e-8


def test_a_pythonfmu_fmu_without_libpython_preload_fails_cleanly(python_arm, tmp_path):
    done = cosim("run", python_arm, "--stop", "0.01", "--python", "never", "--out", tmp_path, check=False,
                 env=python_env())
    assert done.returncode == 1 and "undefined symbol" in done.stderr and "panicked" not in done.stderr


def test_an_fmpy_container_fmu_runs_in_our_master(tmp_path):
    arm, hand = fmu_path("TwoLinkArm"), fmu_path("OperatorForce")
    arm_md, hand_md = read_model_description(arm), read_model_description(hand)
    arm_vars = {v.name: v for v in arm_md.modelVariables}
    hand_vars = {v.name: v for v in hand_md.modelVariables}
    output = ModelVariable(type="Real", variability="continuous", causality="output", initial="calculated",
                           name="elbow")
    container = ModelDescription(
        fmiVersion="2.0", modelName="ArmWithHand", instantiationToken="",
        defaultExperiment=DefaultExperiment(stopTime="2", stepSize="0.01"),
        coSimulation=CoSimulation(fixedInternalStepSize=0.01),
        modelVariables=[ModelVariable(type="Real", variability="continuous", causality="independent", name="time"),
                        output],
    )
    components = [Component(name="hand", filename=hand, modelDescription=hand_md),
                  Component(name="arm", filename=arm, modelDescription=arm_md)]
    configuration = Configuration(
        parallelDoStep=False, modelDescription=container, components=components,
        # FMPy 0.3.32 writes a connection's type as given; its binary wants FMI 3 names (Float64).
        connections=[Connection(components[0], [evolve(hand_vars["F[2]"], type="Float64")],
                                components[1], [evolve(arm_vars["F[2]"], type="Float64")])],
        variableMappings={output: [(components[1], arm_vars["q[2]"])]},
    )
    work = tmp_path / "container"
    work.mkdir()
    create_container_fmu(configuration, work, tmp_path / "ArmWithHand.fmu")
    cosim("run", tmp_path / "ArmWithHand.fmu", "--stop", "2", "--step", "0.01", "--out", tmp_path / "out",
          "--no-feedthrough", "ArmWithHand")
    ours = read_csv(tmp_path / "out" / "ArmWithHand.csv")
    theirs = simulate_fmu(tmp_path / "ArmWithHand.fmu", stop_time=2.0, output_interval=0.01)
    # Both write t_0 .. t_200, the stop time included: the same values at the same times.
    assert len(ours) == len(theirs) == 201
    assert np.allclose(ours["time"], theirs["time"], rtol=0, atol=1e-12)
    assert np.allclose(ours["ArmWithHand.elbow"], theirs["elbow"], rtol=0, atol=1e-12)
    assert np.max(np.abs(ours["ArmWithHand.elbow"])) > 1e-3  # the hand's force moved the arm
