"""Broken systems are refused before anything runs, each with one line naming the culprit."""

import zipfile

import pytest

from conftest import cosim, one_error
from system import SSP


def variant(tmp_path, old, new):
    """Teleoperation.ssp with one edit to its SystemStructure.ssd."""
    path = tmp_path / "broken.ssp"
    with zipfile.ZipFile(SSP) as src, zipfile.ZipFile(path, "w") as dst:
        for name in src.namelist():
            data = src.read(name)
            if name == "SystemStructure.ssd":
                assert old.encode() in data, old
                data = data.replace(old.encode(), new.encode(), 1)
            dst.writestr(name, data)
    return path


def refusal(tmp_path, old, new):
    """The one error line of a short run of the edited system."""
    return one_error(cosim("run", variant(tmp_path, old, new), "--stop", "0.01", "--out", tmp_path, check=False))


CONNECTION = 'startElement="operator" startConnector="F[1]" endElement="master_arm" endConnector="F[1]"'


@pytest.mark.parametrize("old,new,words", [
    (CONNECTION, CONNECTION.replace('endElement="master_arm"', 'endElement="nobody"'),
     "dangling connection: there is no component `nobody`"),
    (CONNECTION, CONNECTION.replace('endConnector="F[1]"', 'endConnector="G[1]"'),
     "declares no connector `G[1]`"),
    (CONNECTION, CONNECTION.replace('endConnector="F[1]"', 'endConnector="F[2]"'),
     "input master_arm.F[2] is driven twice"),
])
def test_broken_connections_are_named(tmp_path, old, new, words):
    assert words in refusal(tmp_path, old, new)


def test_a_connection_from_an_input_is_a_causality_mismatch(tmp_path):
    ssp = variant(tmp_path, 'startElement="master_ctrl" startConnector="u[1]" endElement="master_arm" endConnector="tau[1]"',
                  'startElement="master_ctrl" startConnector="q[1]" endElement="master_arm" endConnector="tau[1]"')
    done = cosim("run", ssp, "--stop", "0.01", "--out", tmp_path, check=False)
    assert done.returncode == 1 and "one end must be an output" in done.stderr, done.stderr
    assert "`master_ctrl.q[1]` (input) and `master_arm.tau[1]` (input)" in done.stderr


def test_a_connector_the_fmu_lacks_is_an_unknown_variable(tmp_path):
    ssp = variant(tmp_path, '<ssd:Connector name="u[1]" kind="output"><ssc:Real/></ssd:Connector>',
                  '<ssd:Connector name="u[1]" kind="output"><ssc:Real/></ssd:Connector><ssd:Connector name="torque" kind="output"><ssc:Real/></ssd:Connector>')
    ssp2 = tmp_path / "broken2.ssp"
    with zipfile.ZipFile(ssp) as src, zipfile.ZipFile(ssp2, "w") as dst:
        for name in src.namelist():
            data = src.read(name)
            if name == "SystemStructure.ssd":
                data = data.replace(b'startElement="master_ctrl" startConnector="u[1]"', b'startElement="master_ctrl" startConnector="torque"', 1)
            dst.writestr(name, data)
    done = cosim("run", ssp2, "--stop", "0.01", "--out", tmp_path, check=False)
    assert done.returncode == 1 and "has no variable `torque`" in done.stderr, done.stderr


def test_an_algebraic_loop_is_reported_by_its_connections(tmp_path):
    """u depends on the controller's inputs and tau_ext on the arm's: wiring master_arm.tau_ext
    into master_ctrl.tau_ff closes a cycle of input-dependent connections with ctrl.u -> arm.tau."""
    connector = '<ssd:Connector name="qd_remote[2]" kind="input"><ssc:Real/></ssd:Connector>'
    ssp = variant(tmp_path, connector, connector + '<ssd:Connector name="tau_ff[1]" kind="input"><ssc:Real/></ssd:Connector>')
    looped = tmp_path / "loop.ssp"
    extra = ('<ssd:Connection startElement="master_arm" startConnector="tau_ext[1]" endElement="master_ctrl" '
             'endConnector="tau_ff[1]"/>')
    with zipfile.ZipFile(ssp) as src, zipfile.ZipFile(looped, "w") as dst:
        for name in src.namelist():
            data = src.read(name)
            if name == "SystemStructure.ssd":
                data = data.replace(b"<ssd:Connections>", b"<ssd:Connections>" + extra.encode(), 1)
            dst.writestr(name, data)
    done = cosim("run", looped, "--stop", "0.01", "--out", tmp_path, check=False)
    assert done.returncode == 1 and "algebraic loop" in done.stderr, done.stderr
    assert "master_arm.tau_ext[1] -> master_ctrl.tau_ff[1]" in done.stderr and "master_ctrl.u[1] -> master_arm.tau[1]" in done.stderr


OPERATOR = '<ssd:Component name="operator" type="application/x-fmu-sharedlibrary" source="resources/OperatorForce.fmu">'
Q1 = 'startElement="master_arm" startConnector="q[1]" endElement="master_ctrl" endConnector="q[1]"/>'


@pytest.mark.parametrize("old,new,words", [
    (OPERATOR, OPERATOR.replace("x-fmu-sharedlibrary", "x-ssp-definition"),
     "resources/OperatorForce.fmu"),
    (OPERATOR, OPERATOR.replace("application/x-fmu-sharedlibrary", "text/plain"),
     "component `operator` has type `text/plain`; cosim runs FMUs (application/x-fmu-sharedlibrary) and nested systems"),
    (Q1, Q1.replace("/>", '><ssc:BooleanMappingTransformation/></ssd:Connection>'),
     "BooleanMappingTransformation has no MapEntry"),
    (Q1, Q1.replace("/>", '><ssc:BooleanMappingTransformation><ssc:MapEntry source="true" target="false"/>'
                          '</ssc:BooleanMappingTransformation></ssd:Connection>'),
     "a BooleanMappingTransformation on a Real value, which SSP defines only for Booleans"),
    (Q1, Q1.replace("/>", '><ssc:SquareTransformation/></ssd:Connection>'),
     "unknown transformation <SquareTransformation>"),
    ('<ssd:ParameterBinding source="resources/paper.ssv"/>',
     '<ssd:ParameterBinding source="resources/paper.ssv"><ssd:ParameterMapping source="resources/map.ssm"/>'
     '</ssd:ParameterBinding>', "parameter mapping resources/map.ssm: cannot read"),
    ("<ssd:Connections>", "<ssd:SignalDictionaries/><ssd:Connections>",
     "signal dictionaries (ssd:SignalDictionaries), which cosim does not read"),
    (Q1, Q1.replace('startConnector="q[1]"', 'startConnector="qd[1]"'),
     "the connection master_arm.qd[1] -> master_ctrl.q[1]: SystemStructure.ssd line 200: `rad/s` (s-1.rad) and "
     "`rad` (rad) are units of different dimensions"),
])
def test_what_would_change_a_number_and_is_not_implemented_is_refused(tmp_path, old, new, words):
    assert words in refusal(tmp_path, old, new)
