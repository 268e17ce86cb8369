"""SSP 1.0 beyond one flat system, each feature on a small system built here from the C fixture
FMUs and checked against values worked out by hand: nested systems with connectors on their
boundaries, parameter bindings with prefixes and mappings, transformations and unit conversion
on connections, nested .ssd and .ssp components, and the warnings and refusals, on their text.
Where FMPy's simulate_ssp supports a feature (nested systems), our Jacobi mode equals it."""

import zipfile

import numpy as np
import pytest
from fmpy.ssp.simulation import simulate_ssp
from fmpy.util import read_csv

from conftest import build_fixture, cosim, one_error

H, STOP = 0.125, 1.0
N = int(STOP / H)
T = H * np.arange(N + 1)
NS = ('xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
      'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
      'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" '
      'xmlns:ssm="http://ssp-standard.org/SSP1/SystemStructureParameterMapping"')


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    root = tmp_path_factory.mktemp("features")
    return {
        "ramp": build_fixture(root, "clock", "ramp.c", "ramp.xml", "ramp"),
        "integrator": build_fixture(root, "clock", "integrator.c", "integrator.xml", "integrator"),
        "typed": build_fixture(root, "typed", "typed.c"),
    }


def connector(name, kind, unit=None, type_="Real"):
    attribute = f' unit="{unit}"' if unit else ""
    return f'<ssd:Connector name="{name}" kind="{kind}"><ssc:{type_}{attribute}/></ssd:Connector>'


def component(name, fmu, connectors, inner="", folder="resources/"):
    return (f'<ssd:Component name="{name}" type="application/x-fmu-sharedlibrary" source="{folder}{fmu}.fmu">'
            f'<ssd:Connectors>{"".join(connectors)}</ssd:Connectors>{inner}</ssd:Component>')


def connection(a, b, inner="", attributes=""):
    """`a` and `b` are `element.connector` or a bare connector of the enclosing system."""
    def end(which, name):
        element, _, port = name.rpartition(".")
        return (f'{which}Element="{element}" ' if element else "") + f'{which}Connector="{port}"'
    return f'<ssd:Connection {end("start", a)} {end("end", b)} {attributes}>{inner}</ssd:Connection>'


def system(name, elements, connections=(), connectors=(), inner=""):
    ports = f'<ssd:Connectors>{"".join(connectors)}</ssd:Connectors>' if connectors else ""
    links = f'<ssd:Connections>{"".join(connections)}</ssd:Connections>' if connections else ""
    return f'<ssd:System name="{name}">{ports}{inner}<ssd:Elements>{"".join(elements)}</ssd:Elements>{links}</ssd:System>'



def document(top, units=""):
    return (f'<?xml version="1.0" encoding="UTF-8"?>\n<ssd:SystemStructureDescription {NS} version="1.0" name="T">'
            f'{top}{units}</ssd:SystemStructureDescription>')


def parameter_set(values, name="set"):
    """An ssv:ParameterSet of (name, value) Reals, or (name, value, unit)."""
    body = "".join(f'<ssv:Parameter name="{v[0]}"><ssv:Real value="{v[1]}"'
                   + (f' unit="{v[2]}"' if len(v) > 2 else "") + "/></ssv:Parameter>" for v in values)
    return f'<ssv:ParameterSet version="1.0" name="{name}"><ssv:Parameters>{body}</ssv:Parameters></ssv:ParameterSet>'


def inline_binding(values, prefix=None, mapping=""):
    p = f' prefix="{prefix}"' if prefix else ""
    return (f'<ssd:ParameterBindings><ssd:ParameterBinding{p}><ssd:ParameterValues>{parameter_set(values)}'
            f'</ssd:ParameterValues>{mapping}</ssd:ParameterBinding></ssd:ParameterBindings>')


def units(*definitions):
    """ssd:Units from (name, base unit attributes)."""
    body = "".join(f'<ssc:Unit name="{n}"><ssc:BaseUnit {a}/></ssc:Unit>' for n, a in definitions)
    return f"<ssd:Units>{body}</ssd:Units>"


def pack(path, ssd, fmus, extra=()):
    """An .ssp holding `ssd`, the named fixture FMUs, and (entry, text) files."""
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("SystemStructure.ssd", ssd)
        for name, fmu in fmus.items():
            z.write(fmu, f"resources/{name}.fmu")
        for entry, data in extra:
            z.writestr(entry, data)
    return path


def run(tmp_path, ssp, *args, stem="T"):
    out = tmp_path / ("out" + "_".join(a.strip("-").replace("=", "") for a in args))
    done = cosim("run", ssp, "--step", str(H), "--stop", str(STOP), "--out", out, *args)
    return read_csv(out / f"{stem}.csv"), done


def integrate(u):
    """x at t_0 .. t_N of x' = u, u held over each step (the integrator fixture)."""
    return np.concatenate([[0.0], np.cumsum(H * np.broadcast_to(np.asarray(u, float), (N,)))])


def ramp(name="ramp", unit=None, inner="", folder="resources/"):
    return component(name, "ramp", [connector("s", "output", unit)], inner, folder)


def integrator(name="integ", unit=None, inner=""):
    ports = [connector("u", "input", unit), connector("z", "output"), connector("y", "output")]
    return component(name, "integrator", ports, inner)


def two_levels():
    """Top{ Source{ramp} -> Sink{integ} }, each subsystem with boundary connectors, and Top's
    own output connector `level` carrying Sink.level, which carries integ.z."""
    source = system("Source", [ramp()], [connection("ramp.s", "out")], [connector("out", "output")])
    sink = system("Sink", [integrator()], [connection("in", "integ.u"), connection("integ.z", "level")],
                  [connector("in", "input"), connector("level", "output")])
    top = system("Top", [source, sink], [connection("Source.out", "Sink.in"), connection("Sink.level", "level")],
                 [connector("level", "output")])
    return document(top)


def test_a_two_level_hierarchy_passes_values_through_every_boundary(fmus, tmp_path):
    ssp = pack(tmp_path / "two.ssp", two_levels(), {"ramp": fmus["ramp"], "integrator": fmus["integrator"]})
    rows, _ = run(tmp_path, ssp, stem="Top")
    names = set(rows.dtype.names)
    assert {"Source.ramp.s", "Sink.integ.z", "Sink.integ.y", "Source.out", "Sink.level", "level"} <= names
    s = 1.0 + T  # ramp.s = offset + t
    assert np.array_equal(rows["Source.ramp.s"], s)
    # The ramp's output depends on no input, so the integrator's step from t_k takes s(t_k).
    assert np.array_equal(rows["Sink.integ.z"], integrate(s[:-1]))
    for alias in ("Sink.level", "level"):
        assert np.array_equal(rows[alias], rows["Sink.integ.z"])
    assert np.array_equal(rows["Source.out"], s)
    info = cosim("info", ssp).stdout
    assert "Source.ramp.s -> Sink.integ.u" in info and "level <- Sink.integ.z" in info, info


def test_jacobi_mode_equals_fmpy_simulate_ssp_on_the_hierarchy(fmus, tmp_path):
    ssp = pack(tmp_path / "two.ssp", two_levels(), {"ramp": fmus["ramp"], "integrator": fmus["integrator"]})
    ours, _ = run(tmp_path, ssp, "--jacobi", stem="Top")
    theirs = simulate_ssp(str(ssp), stop_time=STOP, step_size=H)
    assert len(theirs) == N
    # FMPy labels each row with its step's start: our row k + 1 is its row k.
    for name in ("Source.ramp.s", "Sink.integ.z", "Sink.integ.y", "Source.out", "Sink.level", "level"):
        assert np.array_equal(ours[name][1:], theirs[name]), name
    # The comparison can fail: the hierarchy's values are not all equal to one another.
    assert not np.array_equal(theirs["Sink.integ.z"], theirs["Source.ramp.s"])


def open_input_system(binding=""):
    """Sink{integ} whose input connector `in` nothing drives; Top binds it with `binding`."""
    sink = system("Sink", [integrator()], [connection("in", "integ.u")], [connector("in", "input")])
    return document(system("Top", [sink], inner=binding))


def test_a_system_input_nothing_drives_takes_its_binding_or_param_else_the_start_value(fmus, tmp_path):
    plain = pack(tmp_path / "plain.ssp", open_input_system(), {"integrator": fmus["integrator"]})
    rows, _ = run(tmp_path, plain, stem="Top")
    assert np.array_equal(rows["Sink.integ.z"], integrate(0.0))  # u's start value is 0
    rows, _ = run(tmp_path, plain, "--param", "Sink.in=2", stem="Top")
    assert np.array_equal(rows["Sink.integ.z"], integrate(2.0))
    bound = pack(tmp_path / "bound.ssp", open_input_system(inline_binding([("Sink.in", 3)])),
                 {"integrator": fmus["integrator"]})
    rows, _ = run(tmp_path, bound, stem="Top")
    assert np.array_equal(rows["Sink.integ.z"], integrate(3.0))
    rows, _ = run(tmp_path, bound, "--param", "Sink.in=0.5", stem="Top")  # the run's value wins
    assert np.array_equal(rows["Sink.integ.z"], integrate(0.5))
    assert "Sink.in input" in cosim("info", bound).stdout


MAPPING = ('<ssm:ParameterMapping version="1.0"><ssm:MappingEntry source="{source}" target="offset">'
           '<ssc:LinearTransformation factor="2" offset="1"/></ssm:MappingEntry></ssm:ParameterMapping>')


def offset_of(tmp_path, fmus, ramp_inner="", top_inner="", extra=(), name="p"):
    """The ramp's offset as the run applied it (ramp.s at t = 0)."""
    ssd = document(system("Top", [ramp(inner=ramp_inner)], inner=top_inner))
    ssp = pack(tmp_path / f"{name}.ssp", ssd, {"ramp": fmus["ramp"]}, extra)
    rows, _ = run(tmp_path, ssp, stem="Top")
    assert np.array_equal(rows["ramp.s"], rows["ramp.s"][0] + T)
    return rows["ramp.s"][0]


def test_parameter_bindings_apply_in_the_standards_order(fmus, tmp_path):
    assert offset_of(tmp_path, fmus, name="default") == 1.0  # the FMU's start value
    assert offset_of(tmp_path, fmus, inline_binding([("offset", 4)]), name="own") == 4.0
    # Later bindings of one element override earlier ones.
    two = inline_binding([("offset", 4)]).replace("</ssd:ParameterBindings>", "") + \
        inline_binding([("offset", 6)]).replace("<ssd:ParameterBindings>", "")
    assert offset_of(tmp_path, fmus, two, name="later") == 6.0
    # The enclosing system's binding overrides the component's.
    assert offset_of(tmp_path, fmus, inline_binding([("offset", 4)]), inline_binding([("ramp.offset", 5)]),
                     name="outer") == 5.0
    # A prefix is prepended to the set's names (a component's set applied at the system).
    assert offset_of(tmp_path, fmus, top_inner=inline_binding([("offset", 7)], prefix="ramp."), name="prefix") == 7.0


def test_parameter_mappings_rename_and_transform_inline_and_from_a_file(fmus, tmp_path):
    inline = f"<ssd:ParameterMapping>{MAPPING.format(source='off')}</ssd:ParameterMapping>"
    assert offset_of(tmp_path, fmus, inline_binding([("off", 4)], mapping=inline), name="inline") == 9.0
    from_file = '<ssd:ParameterMapping source="resources/map.ssm"/>'
    extra = [("resources/map.ssm", MAPPING.format(source="off"))]
    assert offset_of(tmp_path, fmus, inline_binding([("off", 4)], mapping=from_file), extra=extra,
                     name="file") == 9.0
    # The mapping sees the names after the prefix.
    mapped = MAPPING.format(source="ramp.off").replace('target="offset"', 'target="ramp.offset"')
    top = inline_binding([("off", 4)], prefix="ramp.", mapping=f"<ssd:ParameterMapping>{mapped}</ssd:ParameterMapping>")
    assert offset_of(tmp_path, fmus, top_inner=top, name="prefixed") == 9.0
    ssd = document(system("Top", [ramp(inner=inline_binding([("off", 4)], mapping=from_file))]))
    ssp = pack(tmp_path / "info.ssp", ssd, {"ramp": fmus["ramp"]}, extra)
    info = cosim("info", ssp).stdout
    assert "mapped by resources/map.ssm line 1 from `off` (LinearTransformation factor 2 offset 1)" in info, info


def test_a_parameter_in_another_unit_is_converted_to_its_connectors(fmus, tmp_path):
    port = '<ssd:Connectors><ssd:Connector name="offset" kind="parameter"><ssc:Real unit="m"/></ssd:Connector>' \
           '<ssd:Connector name="s" kind="output"><ssc:Real unit="m"/></ssd:Connector></ssd:Connectors>'
    binding = inline_binding([("offset", 1500, "mm")]).replace("</ssv:Parameters>",
        '</ssv:Parameters><ssv:Units><ssc:Unit name="mm"><ssc:BaseUnit m="1" factor="0.001"/></ssc:Unit>'
        '<ssc:Unit name="m"><ssc:BaseUnit m="1"/></ssc:Unit></ssv:Units>')
    ssd = document(system("Top", [f'<ssd:Component name="ramp" source="resources/ramp.fmu">{port}{binding}'
                                  '</ssd:Component>']))
    rows, _ = run(tmp_path, pack(tmp_path / "mm.ssp", ssd, {"ramp": fmus["ramp"]}), stem="Top")
    assert rows["ramp.s"][0] == 1500 * 0.001


UNITS = units(("mm", 'm="1" factor="0.001"'), ("m", 'm="1"'), ("degC", 'K="1" offset="273.15"'), ("K", 'K="1"'))


def chain(fmus, tmp_path, name, from_unit, to_unit, inner="", attributes=""):
    ssd = document(system("Top", [ramp(unit=from_unit), integrator(unit=to_unit)],
                          [connection("ramp.s", "integ.u", inner, attributes)]), UNITS)
    return pack(tmp_path / f"{name}.ssp", ssd, {"ramp": fmus["ramp"], "integrator": fmus["integrator"]})


@pytest.mark.parametrize("from_unit,to_unit,inner,attributes,u", [
    ("mm", "m", "", "", lambda s: 0.001 * s),
    ("m", "mm", "", "", lambda s: s / 0.001),
    ("degC", "K", "", "", lambda s: s + 273.15),
    # Unit conversion first, then the connection's LinearTransformation (SSP 1.0, ssc).
    ("mm", "m", '<ssc:LinearTransformation factor="2" offset="3"/>', "", lambda s: 2 * (0.001 * s) + 3),
    ("mm", "m", '<ssc:LinearTransformation factor="2" offset="3"/>', 'suppressUnitConversion="true"',
     lambda s: 2 * s + 3),
    ("mm", "m", "", 'suppressUnitConversion="true"', None),
])
def test_connections_convert_units_and_transform(fmus, tmp_path, from_unit, to_unit, inner, attributes, u):
    ssp = chain(fmus, tmp_path, "c", from_unit, to_unit, inner, attributes)
    rows, _ = run(tmp_path, ssp, stem="Top")
    s = rows["ramp.s"]
    unchanged = integrate(s[:-1])
    if u is None:  # suppressed and untransformed: the value arrives as it left
        assert np.array_equal(rows["integ.z"], unchanged)
    else:
        assert np.allclose(rows["integ.z"], integrate(u(s[:-1])), rtol=1e-14, atol=0)
        assert not np.allclose(rows["integ.z"], unchanged)


def typed_ssp(tmp_path, fmus, name):
    """a.count -> b.int_in, then b's outputs that depend on that input (twice, an Integer;
    negated, a Boolean; mode_seen, an Enumeration) -> c's inputs: c reads b's Integer, Boolean
    and Enumeration outputs of the same step."""
    ins = [connector("int_in", "input", type_="Integer"), connector("bool_in", "input", type_="Boolean"),
           connector("enum_in", "input", type_="Enumeration name=\"Mode\"")]
    outs = [connector("count", "output", type_="Integer"), connector("twice", "output", type_="Integer"),
            connector("negated", "output", type_="Boolean"),
            connector("mode_seen", "output", type_="Enumeration name=\"Mode\"")]
    links = [connection("a.count", "b.int_in"), connection("b.twice", "c.int_in"),
             connection("b.negated", "c.bool_in"), connection("b.mode_seen", "c.enum_in")]
    ssd = document(system("Top", [component(n, "typed", ins + outs) for n in "abc"], links))
    return pack(tmp_path / f"{name}.ssp", ssd, {"typed": fmus["typed"]})


def test_a_group_steps_members_fed_other_types_of_the_same_step_as_the_in_process_run_does(fmus, tmp_path):
    """In one worker, the steps of a group cross in one round trip where a member's inputs of the
    same step are Reals the worker reads itself (tests/test_clock.py); here c reads b's Integer,
    Boolean and Enumeration outputs of the same step, so b and c cross in round trips of their
    own. The rows are the in-process run's byte for byte. (One thread: the default times the
    first 50 steps one member at a time.)"""
    ssp = typed_ssp(tmp_path, fmus, "typed")
    rows = {}
    for name, flags in [("alone", []), ("grouped", ["--isolate-group", "all", "--threads", "1"])]:
        cosim("run", ssp, "--step", str(H), "--stop", str(STOP), *flags, "--out", tmp_path / name)
        rows[name] = (tmp_path / name / "Top.csv").read_bytes()
    assert rows["alone"] == rows["grouped"]
    lines = rows["alone"].decode().splitlines()
    assert len(lines) == N + 2 and len({line.split(",", 1)[1] for line in lines[1:]}) > 1, lines


def test_incompatible_or_undefined_units_are_refused_naming_both_ends(fmus, tmp_path):
    error = one_error(cosim("run", chain(fmus, tmp_path, "bad", "m", "K"), "--out", tmp_path, check=False))
    assert "the connection ramp.s -> integ.u" in error and "`m` (m) and `K` (K) are units of different dimensions" in error
    error = one_error(cosim("run", chain(fmus, tmp_path, "undefined", "m", "furlong"), "--out", tmp_path, check=False))
    assert "cannot convert `m` to `furlong`: `furlong` has no definition" in error, error


def typed_pair(tmp_path, fmus, name, inner=("", "", "")):
    """a.count -> b.int_in, a.even -> b.bool_in, a.mode -> b.enum_in, each with its `inner`."""
    ports_a = [connector("count", "output", type_="Integer"), connector("even", "output", type_="Boolean"),
               connector("mode", "output", type_="Enumeration name=\"Mode\"")]
    ports_b = [connector("int_in", "input", type_="Integer"), connector("bool_in", "input", type_="Boolean"),
               connector("enum_in", "input", type_="Enumeration name=\"Mode\"")]
    links = [connection("a.count", "b.int_in", inner[0]), connection("a.even", "b.bool_in", inner[1]),
             connection("a.mode", "b.enum_in", inner[2])]
    ssd = document(system("Top", [component("a", "typed", ports_a), component("b", "typed", ports_b)], links))
    ssp = pack(tmp_path / f"{name}.ssp", ssd, {"typed": fmus["typed"]})
    rows, _ = run(tmp_path, ssp, "--outputs", "b.twice", "b.negated", "b.mode_seen", stem="Top")
    return rows


def test_mapping_transformations_map_integers_booleans_and_enumeration_items(fmus, tmp_path):
    plain = typed_pair(tmp_path, fmus, "plain")
    mapped = typed_pair(tmp_path, fmus, "mapped", (
        '<ssc:IntegerMappingTransformation><ssc:MapEntry source="1" target="10"/>'
        '<ssc:MapEntry source="2" target="-4"/></ssc:IntegerMappingTransformation>',
        '<ssc:BooleanMappingTransformation><ssc:MapEntry source="true" target="false"/>'
        '<ssc:MapEntry source="false" target="true"/></ssc:BooleanMappingTransformation>',
        '<ssc:EnumerationMappingTransformation><ssc:MapEntry source="one" target="three"/>'
        '<ssc:MapEntry source="three" target="one"/></ssc:EnumerationMappingTransformation>'))
    # b.twice = 2 * int_in, b.negated = not bool_in, b.mode_seen = enum_in: what b received.
    received = plain["b.twice"] // 2
    assert set(received) >= {1, 2, 3}
    expected = [{1: 10, 2: -4}.get(int(x), int(x)) for x in received]
    assert list(mapped["b.twice"] // 2) == expected
    assert list(mapped["b.negated"]) == [not x for x in plain["b.negated"]]
    swap = {1: 3, 3: 1, 2: 2}  # Mode: one = 1, two = 2, three = 3
    assert list(mapped["b.mode_seen"]) == [swap[int(x)] for x in plain["b.mode_seen"]]


def test_a_mapping_to_an_item_the_destination_lacks_is_refused(fmus, tmp_path):
    with pytest.raises(AssertionError, match="item `one` to `four`, which the destination's enumeration does not have"):
        typed_pair(tmp_path, fmus, "four", ("", "", '<ssc:EnumerationMappingTransformation>'
                   '<ssc:MapEntry source="one" target="four"/></ssc:EnumerationMappingTransformation>'))


def test_a_component_that_is_another_ssd_or_ssp_runs_as_a_nested_system(fmus, tmp_path):
    # References resolve against the SSD that makes them: inner.ssd lies beside the FMU.
    inner = document(system("Inner", [ramp(folder="")], [connection("ramp.s", "out")], [connector("out", "output")]))
    nested = '<ssd:Component name="Src" type="application/x-ssp-definition" source="resources/inner.ssd">' \
             f'<ssd:Connectors>{connector("out", "output")}</ssd:Connectors>' \
             f'{inline_binding([("ramp.offset", 2)])}</ssd:Component>'
    top = document(system("Top", [nested, integrator()], [connection("Src.out", "integ.u")]))
    ssp = pack(tmp_path / "ssd.ssp", top, {"integrator": fmus["integrator"]},
               [("resources/inner.ssd", inner), ("resources/ramp.fmu", fmus["ramp"].read_bytes())])
    rows, _ = run(tmp_path, ssp, stem="Top")
    s = 2.0 + T  # the component's binding reaches the nested system's ramp
    assert np.array_equal(rows["Src.ramp.s"], s) and np.array_equal(rows["Src.out"], s)
    assert np.array_equal(rows["integ.z"], integrate(s[:-1]))
    inner_ssp = pack(tmp_path / "inner.ssp", inner.replace('source="ramp.fmu"', 'source="resources/ramp.fmu"'),
                     {"ramp": fmus["ramp"]})
    packaged = nested.replace("x-ssp-definition", "x-ssp-package").replace("inner.ssd", "inner.ssp")
    top = document(system("Top", [packaged, integrator()], [connection("Src.out", "integ.u")]))
    outer = tmp_path / "ssp.ssp"
    pack(outer, top, {"integrator": fmus["integrator"]}, [("resources/inner.ssp", inner_ssp.read_bytes())])
    rows, _ = run(tmp_path, outer, stem="Top")
    assert np.array_equal(rows["integ.z"], integrate(s[:-1]))
    selfish = nested.replace("resources/inner.ssd", "SystemStructure.ssd")
    looped = pack(tmp_path / "self.ssp", document(system("Top", [selfish])), {})
    error = one_error(cosim("run", looped, "--out", tmp_path, check=False))
    assert "a system cannot contain itself" in error, error


def test_what_the_schema_does_not_allow_is_a_warning_naming_file_and_line(fmus, tmp_path):
    ssd = document(system("Top", [ramp(), integrator()],
                          [connection("ramp.s", "integ.u", attributes='colour="red"')]))
    ssv = parameter_set([("ramp.offset", 2)]).replace("<ssv:Parameters>", "<ssv:Paramaters/><ssv:Parameters>")
    ssd = ssd.replace("<ssd:Elements>", '<ssd:ParameterBindings><ssd:ParameterBinding source="resources/p.ssv"/>'
                                        "</ssd:ParameterBindings><ssd:Elements>")
    ssp = pack(tmp_path / "warn.ssp", ssd, {"ramp": fmus["ramp"], "integrator": fmus["integrator"]},
               [("resources/p.ssv", ssv)])
    rows, done = run(tmp_path, ssp, stem="Top")
    assert rows["ramp.s"][0] == 2.0  # the run goes on
    warnings = [line for line in done.stderr.splitlines() if line.startswith("warning:")]
    assert any("SystemStructure.ssd line 2: <Connection> has an attribute `colour`" in w for w in warnings), warnings
    assert any("resources/p.ssv line 1: <Paramaters> is not an element SSP 1.0 allows inside <ParameterSet>" in w
               for w in warnings), warnings
    assert "`colour`" in cosim("info", ssp).stdout


@pytest.mark.parametrize("edit,words", [
    (lambda s: s.replace("<ssd:Connections>", '<ssd:Connections><ssd:Connection startElement="ramp" startConnector="s" '
                         'endConnector="level"/>').replace('<ssd:Elements>', f'<ssd:Connectors>'
                         f'{connector("level", "output", "mm")}</ssd:Connectors><ssd:Elements>'),
     "system output `level`: the way from ramp.s changes the value"),
    (lambda s: s.replace("<ssd:Elements>", '<ssd:Elements><ssd:SignalDictionaryReference name="d" dictionary="x"/>'),
     "a signal dictionary reference, which cosim does not read"),
    (lambda s: s.replace('name="ramp" type="application/x-fmu-sharedlibrary"',
                         'name="ramp" type="application/x-fmu-sharedlibrary" implementation="ModelExchange"'),
     "it has no <ModelExchange>; run it as Co-Simulation"),
    (lambda s: s.replace('name="ramp" type="application/x-fmu-sharedlibrary"',
                         'name="ramp" type="application/x-fmu-sharedlibrary" implementation="ScheduledExecution"'),
     "asks for implementation `ScheduledExecution`; SSP 1.0 has any, CoSimulation and ModelExchange"),
    (lambda s: s.replace("<ssd:Elements>", inline_binding([("off", 1)], mapping=(
        '<ssd:ParameterMapping><ssm:ParameterMapping version="1.0"><ssm:MappingEntry source="off"/>'
        '</ssm:ParameterMapping></ssd:ParameterMapping>')) + "<ssd:Elements>"),
     "mapping entry: <MappingEntry> lacks the required attribute `target`"),
    (lambda s: s.replace('name="integ"', 'name="in.teg"'), "element name `in.teg` contains a dot"),
])
def test_what_cosim_cannot_do_faithfully_is_refused_in_one_line(fmus, tmp_path, edit, words):
    ssd = edit(document(system("Top", [ramp(unit="m"), integrator(unit="m")], [connection("ramp.s", "integ.u")]),
                        UNITS))
    ssp = pack(tmp_path / "refused.ssp", ssd, {"ramp": fmus["ramp"], "integrator": fmus["integrator"]})
    assert words in one_error(cosim("run", ssp, "--out", tmp_path, check=False))


def test_enumeration_items_and_mapped_booleans_set_a_components_inputs(fmus, tmp_path):
    values = ('<ssv:Parameter name="enum_in"><ssv:Enumeration value="three"/></ssv:Parameter>'
              '<ssv:Parameter name="flag"><ssv:Boolean value="true"/></ssv:Parameter>'
              '<ssv:Parameter name="n"><ssv:Integer value="2"/></ssv:Parameter>')
    mapping = ('<ssd:ParameterMapping><ssm:ParameterMapping version="1.0">'
               '<ssm:MappingEntry source="flag" target="bool_in"><ssc:BooleanMappingTransformation>'
               '<ssc:MapEntry source="true" target="false"/></ssc:BooleanMappingTransformation></ssm:MappingEntry>'
               '<ssm:MappingEntry source="n" target="int_in"><ssc:IntegerMappingTransformation>'
               '<ssc:MapEntry source="2" target="21"/></ssc:IntegerMappingTransformation></ssm:MappingEntry>'
               '</ssm:ParameterMapping></ssd:ParameterMapping>')
    binding = (f'<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues><ssv:ParameterSet version="1.0" '
               f'name="p"><ssv:Parameters>{values}</ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues>'
               f'{mapping}</ssd:ParameterBinding></ssd:ParameterBindings>')
    ports = [connector("mode_seen", "output", type_="Enumeration name=\"Mode\""),
             connector("negated", "output", type_="Boolean"), connector("twice", "output", type_="Integer")]
    ssd = document(system("Top", [component("b", "typed", ports, binding)]))
    ssp = pack(tmp_path / "enum.ssp", ssd, {"typed": fmus["typed"]})
    rows, _ = run(tmp_path, ssp, "--outputs", "b.mode_seen", "b.negated", "b.twice", stem="Top")
    assert set(rows["b.mode_seen"]) == {3}  # Mode.three
    assert set(rows["b.negated"]) == {1}  # true mapped to false, negated
    assert set(rows["b.twice"]) == {42}  # 2 mapped to 21, doubled
    wrong = ssd.replace('value="three"', 'value="four"')
    error = one_error(cosim("run", pack(tmp_path / "four.ssp", wrong, {"typed": fmus["typed"]}), "--out", tmp_path,
                            check=False))
    assert "`four` is not an item of its enumeration (one, two, three)" in error, error


def test_archives_nested_beyond_the_limit_are_refused(fmus, tmp_path):
    """An .ssp inside an .ssp inside ...: at most 16 are unpacked for one system (an archive
    that contains itself would otherwise unpack without end)."""
    inner = pack(tmp_path / "level0.ssp", document(system("L0", [ramp()])), {"ramp": fmus["ramp"]})
    for level in range(1, 18):
        nested = ('<ssd:Component name="In" type="application/x-ssp-package" source="resources/inner.ssp"/>')
        inner = pack(tmp_path / f"level{level}.ssp", document(system(f"L{level}", [nested])), {},
                     [("resources/inner.ssp", inner.read_bytes())])
    error = one_error(cosim("info", inner, check=False))
    assert "more than 16 nested .ssp archives" in error, error
    shallow = tmp_path / "level3.ssp"
    assert "In.In.In.ramp" in cosim("info", shallow).stdout
