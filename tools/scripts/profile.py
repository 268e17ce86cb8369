"""Where a `cosim run` of the paper case spends its instructions, per communication step and by
component, from two callgrind runs: a long one and a near-empty one, whose difference is the
stepping alone; and the printing of every row, from a run that writes the whole CSV.

    python tools/scripts/profile.py [target/fmu/Teleoperation.ssp] [--steps 2000]

Needs valgrind (callgrind). Instruction counts are exact and repeatable, unlike times on a
shared machine; they do not show stalls (a store-forwarding stall is one instruction).
"""
import argparse
import collections
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

# Functions of the master binary that are not stepping, by name.
PRINTING = re.compile(r"zmij|shortest|csv::|Batch|printer|memrchr|write_label|Decimal|fmt::")
UNPACKING = re.compile(r"zlib|inflate|crc32|zip::|archive")


def self_costs(path):
    """{(object, function): self instructions} from a callgrind output file. Functions of
    different objects may share a name id (no debug info: one `???` file), so the object is
    taken from the `ob=` context of each cost, not from the function."""
    names = {"ob": {}, "fn": {}}
    costs = collections.Counter()
    ob = fn = None
    skip_next = False

    def name(kind, text):
        m = re.match(r"\((\d+)\)(?: (.*))?", text)
        if not m:
            return text
        if m.group(2) is not None:
            names[kind][m.group(1)] = m.group(2)
        return names[kind].get(m.group(1), text)

    for line in Path(path).read_text(errors="replace").splitlines():
        if line.startswith("ob="):
            ob = name("ob", line[3:])
        elif line.startswith("fn="):
            fn = name("fn", line[3:])
        elif line.startswith("cob="):
            name("ob", line[4:])
        elif line.startswith("cfn="):
            name("fn", line[4:])
        elif line.startswith("calls="):
            skip_next = True
        elif line and (line[0].isdigit() or line[0] in "+-*"):
            if skip_next:
                skip_next = False
                continue
            parts = line.split()
            if len(parts) >= 2:
                costs[(ob, fn)] += int(parts[1])
    return costs


def component(ob, fn):
    """The reader's name for where an instruction ran."""
    base = Path(ob or "?").name
    for model, label in [("TwoLinkArm", "arms (TwoLinkArm x2)"), ("AdaptiveSmc", "controllers (AdaptiveSmc x2)"),
                         ("TransportDelay", "delays (TransportDelay x2)"), ("OperatorForce", "operator (OperatorForce)")]:
        if base.startswith(model):
            return label
    if base.startswith("libm"):
        return "sin, cos (libm, for the arms and controllers)"
    if base.startswith("cosim"):
        if PRINTING.search(fn or ""):
            return "printing the CSV"
        if UNPACKING.search(fn or ""):
            return "unpacking the archives"
        return "the master (setting, stepping, getting, checking)"
    return "system libraries (libc, the loader, the kernel's share not counted)"


def callgrind(args, out):
    subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}",
                    str(ROOT / "target/release/cosim"), "run", *args, "--quiet"],
                   check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    by = collections.Counter()
    for (ob, fn), n in self_costs(out).items():
        by[component(ob, fn)] += n
    return by


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("ssp", nargs="?", default=str(ROOT / "target/fmu/Teleoperation.ssp"))
    parser.add_argument("--steps", type=int, default=2000)
    a = parser.parse_args()
    h = 1e-3
    stop = a.steps * h
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        quiet = ["--out", str(out / "csv")]
        empty = callgrind([a.ssp, "--stop", str(h), *quiet], out / "empty.cg")
        # One row at the end: the stepping without printing.
        stepping = callgrind([a.ssp, "--stop", str(stop), "--output-interval", str(stop), *quiet], out / "step.cg")
        full = callgrind([a.ssp, "--stop", str(stop), *quiet], out / "full.cg")
    steps = a.steps - 1
    rows = []
    for name in sorted(set(stepping) | set(full), key=lambda n: -(stepping[n] - empty[n])):
        per_step = (stepping[name] - empty[name]) / steps
        printing = (full[name] - stepping[name]) / steps
        rows.append((name, per_step, printing))
    total = sum(r[1] for r in rows)
    print(f"instructions per communication step of the paper case ({a.steps} steps of 1 ms, callgrind):\n")
    print("| where | stepping | share | printing the row |")
    print("|---|---|---|---|")
    for name, per_step, printing in rows:
        if abs(per_step) < 1 and abs(printing) < 1:
            continue
        print(f"| {name} | {per_step:,.0f} | {100 * per_step / total:.0f} % | {printing:,.0f} |")
    print(f"| all | {total:,.0f} | 100 % | {sum(r[2] for r in rows):,.0f} |")
    print(f"\nfixed cost of a run (start-up and clean-up, no steps): {sum(empty.values()):,} instructions, "
          f"of which unpacking the archives {empty['unpacking the archives']:,}")


if __name__ == "__main__":
    sys.exit(main())
