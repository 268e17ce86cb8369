"""Runs the sweeps of docs/ATLAS.md with target/release/cosim, refines each along the delay
where the tracking error changes (between two neighbouring delays whose larger-joint RMS
tracking errors differ by more than TOLERANCE, every delay at SPACING is run too), keeps the
merged results in docs/atlas/<name>/sweep.csv with three heatmaps of the coarse grid, and
prints per sweep, for each value of its second axis, the error at a few delays, the longest
delay that keeps it below 0.1 rad and the number of failed (diverged) cases.

    python3 tools/scripts/atlas.py            # all sweeps (about ten minutes on 2 cores)
    python3 tools/scripts/atlas.py jitter     # one of them
    python3 tools/scripts/atlas.py --summary  # the tables again, from docs/atlas/*/sweep.csv
"""

import csv
import pathlib
import shutil
import subprocess

ROOT = pathlib.Path(__file__).resolve().parents[2]
COSIM = ROOT / "target" / "release" / "cosim"
SSP = "target/fmu/Teleoperation.ssp"
DELAY = "fwd_delay.delay,bwd_delay.delay=0:5:0.05"
SWEEPS = {
    "jitter": ["--vary", DELAY, "--vary", "fwd_delay.jitter,bwd_delay.jitter=0,0.01,0.05,0.1,0.2", "--seeds", "3"],
    "loss": ["--vary", DELAY, "--vary", "fwd_delay.loss,bwd_delay.loss=0,0.05,0.1,0.2,0.4", "--seeds", "3"],
    "packet_period": ["--vary", DELAY, "--vary", "fwd_delay.packet_period,bwd_delay.packet_period=0,0.005,0.01,0.02,0.05,0.1"],
    "masses": ["--vary", DELAY, "--vary",
               "master_arm.m1,master_arm.m2,slave_arm.m1,slave_arm.m2=0.5,0.75,0.9,0.99,1.01,1.1,1.25,1.5"],
    "c2": ["--vary", DELAY, "--vary", "master_ctrl.C2,slave_ctrl.C2=0.001,0.01,0.1,0.5,1,2,5"],
    "c2_fixed_gain": ["--vary", DELAY, "--vary", "master_ctrl.C2,slave_ctrl.C2=0.001,0.01,0.1,0.5,1,2,5",
                      "--param", "master_ctrl.adaptive=false", "--param", "slave_ctrl.adaptive=false",
                      "--param", "master_ctrl.k0=5", "--param", "slave_ctrl.k0=5"],
}
KEPT = ["tracking_rms_rad", "tracking_max_rad", "u_slave_total_variation_Nm_per_s"]
TOLERANCE = 0.02  # rad: neighbouring delays whose errors differ by more get the delays between
SPACING = 0.01  # s: the delays run between them (a multiple of the 1 ms step)


def command(name):
    return ["cosim", "sweep", SSP, *SWEEPS[name], "--out", f"out/atlas/{name}", "--quiet"]


def read(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


def larger(row, columns):
    """The larger joint's value of a metric in `row` (NaN for a failed case)."""
    return max(float(row[c]) for c in columns) if row[columns[0]] != "" else float("nan")


def refinements(header, rows):
    """Per value of the second axis, the delays to add: every SPACING between two neighbours
    whose larger-joint RMS errors differ by more than TOLERANCE (or where one failed)."""
    rms = [header.index("tracking_rms_rad[1]"), header.index("tracking_rms_rad[2]")]
    wanted = {}
    for second in dict.fromkeys(r[1] for r in rows):
        line = sorted((float(r[0]), larger(r, rms)) for r in rows if r[1] == second)
        added = []
        for (d0, e0), (d1, e1) in zip(line, line[1:]):
            if not abs(e1 - e0) <= TOLERANCE:
                steps = round((d1 - d0) / SPACING)
                added += [round(d0 + k * SPACING, 10) for k in range(1, steps)]
        if added:
            wanted[second] = added
    return wanted


def run(name):
    args = command(name)
    done = subprocess.run([str(COSIM), *args[1:]], cwd=ROOT, capture_output=True, text=True)
    out = ROOT / "out" / "atlas" / name
    docs = ROOT / "docs" / "atlas" / name
    docs.mkdir(parents=True, exist_ok=True)
    for metric in KEPT:
        shutil.copy(out / f"heatmap_{metric}.png", docs / f"{metric}.png")
    header, rows = read(out / "sweep.csv")
    # The same sweep at the added delays, one value of the second axis at a time.
    axes = [i for i, a in enumerate(SWEEPS[name]) if a == "--vary"]
    rest = [a for i, a in enumerate(SWEEPS[name]) if i not in axes and i - 1 not in axes]
    delay_names, second_names = (SWEEPS[name][i + 1].split("=")[0] for i in axes)
    for k, (second, delays) in enumerate(refinements(header, rows).items()):
        folder = out / f"refined{k}"
        subprocess.run([str(COSIM), "sweep", SSP, "--vary", f"{delay_names}={','.join(map(str, delays))}",
                        "--vary", f"{second_names}={second}", *rest, "--out", str(folder), "--quiet"],
                       cwd=ROOT, capture_output=True, text=True)
        rows += read(folder / "sweep.csv")[1]
    order = list(dict.fromkeys(r[1] for r in rows))
    rows.sort(key=lambda r: (order.index(r[1]), float(r[0])))
    with open(docs / "sweep.csv", "w", newline="") as f:
        csv.writer(f, lineterminator="\n").writerows([header, *rows])
    print(f"## {name}: {' '.join(args)}  (exit {done.returncode}), refined to {len(rows)} cases")
    summarize(header, rows)


SHOWN_DELAYS = ["0.0", "0.1", "0.25", "0.5", "1.0", "2.5", "5.0"]


def summarize(header, rows):
    """A markdown table: per value of the second axis, the larger joint's RMS tracking error at
    a few delays, the delays up to which it stays below 0.1 rad, and the failed cases."""
    rms = [header.index("tracking_rms_rad[1]"), header.index("tracking_rms_rad[2]")]
    tv = [header.index("u_slave_total_variation_Nm_per_s[1]"), header.index("u_slave_total_variation_Nm_per_s[2]")]
    print(f"| {header[1]} | " + " | ".join(f"RMS at {d} s" for d in SHOWN_DELAYS)
          + " | RMS < 0.1 rad up to | slave torque variation at 2.5 s | failed |")
    print("|---" * (len(SHOWN_DELAYS) + 4) + "|")
    for second in dict.fromkeys(r[1] for r in rows):
        cases = {f"{float(r[0]):.10g}": r for r in rows if r[1] == second}
        value = lambda r, cols: max(float(r[c]) for c in cols) if r[cols[0]] != "" else float("nan")
        ok = sorted((float(d), value(r, rms)) for d, r in cases.items() if r[rms[0]] != "")
        longest = 0.0
        for d, e in ok:
            if e >= 0.1:
                break
            longest = d
        failed = sum(1 for r in cases.values() if r[rms[0]] == "")
        shown = [cases.get(f"{float(d):.10g}") for d in SHOWN_DELAYS]
        cells = [f"{value(r, rms):.3g}" if r else "" for r in shown]
        at = cases.get("2.5")
        print(f"| {second} | " + " | ".join(cells) + f" | {longest:g} s | "
              f"{value(at, tv):.3g} N.m/s | {failed} |")


def summary_only(name):
    header, rows = read(ROOT / "docs" / "atlas" / name / "sweep.csv")
    print(f"## {name}: {' '.join(command(name))}")
    summarize(header, rows)


if __name__ == "__main__":
    import argparse

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("names", nargs="*", metavar="SWEEP", help=f"which sweeps (default all): {', '.join(SWEEPS)}")
    parser.add_argument("--summary", action="store_true", help="only print the summaries of sweeps already run")
    args = parser.parse_args()
    unknown = [n for n in args.names if n not in SWEEPS]
    if unknown:
        parser.error(f"no sweep {unknown[0]!r} (the sweeps are {', '.join(SWEEPS)})")
    for name in args.names or list(SWEEPS):
        summary_only(name) if args.summary else run(name)
