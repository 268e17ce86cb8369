"""The fuzz harness (tests/fuzz.py) in bounded time: mutated archives, descriptions, SSD and
SSV files through `cosim info` and `cosim run`, and random FMI call sequences. More cases:
`pytest tests/test_fuzz.py --fuzz-cases 5000`, or `python tests/fuzz.py --cases 5000`."""

import fuzz
from conftest import build_fixture


def test_no_mutated_input_crashes_hangs_or_escapes(tmp_path, request):
    cases = request.config.getoption("--fuzz-cases")
    problems = fuzz.campaign(tmp_path, cases, seed=2026, call_cases=max(4, cases // 25), calls=5000)
    assert problems == [], "\n".join(problems[:20])


def test_the_harness_sees_a_crash_and_a_write_outside_out(tmp_path):
    """The checks can fail: an FMU crashing in process, and a file left outside `out`."""
    crasher = build_fixture(tmp_path, "crasher", "crasher.c")
    case = tmp_path / "case"
    case.mkdir()
    problem = fuzz.run_cosim(case, ["run", str(crasher), "--param", "crasher.mode=1", "--out", "out"])
    assert problem is not None and problem.startswith("exit -11"), problem
    (case / "tmp").mkdir(exist_ok=True)
    (case / "tmp" / "stray").write_text("left behind")
    assert "left" in fuzz.run_cosim(case, ["info", str(crasher)])
