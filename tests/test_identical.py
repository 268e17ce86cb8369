"""The results are locked: every byte of the paper case's CSV, the noiseless case's, a delay
sweep's sweep.csv and Multilateral.ssp's CSV. A speed-up must leave
them all unchanged; a change that moves them on purpose (a new output, a fixed bug) says so in
its commit and updates the checksums here."""

import hashlib

import pytest

from conftest import FMU_DIR, cosim

SSP = FMU_DIR / "Teleoperation.ssp"
MULTI = FMU_DIR / "Multilateral.ssp"

LOCKED = {
    "paper": ((SSP,), "Teleoperation.csv", "7e62478fd0648c2e88ce80386c71ca0a62247ef295e801f5b1ede257ed681681"),
    "noiseless": ((SSP, "--parameter-set", "resources/paper_noiseless.ssv"), "Teleoperation.csv",
                  "4b162f8076843af19f4b576beaf27f0f2162542e065bfd130a41c79e0b529766"),
    "multilateral": ((MULTI,), "Multilateral.csv", "f6762a990d3f83d074a2563ba2746d9c9308fde461815b2ee05afe468e35002f"),
}


@pytest.mark.parametrize("case", LOCKED)
def test_a_run_is_bit_identical_to_the_locked_one(case, tmp_path):
    args, name, digest = LOCKED[case]
    cosim("run", *args, "--out", tmp_path)
    assert hashlib.sha256((tmp_path / name).read_bytes()).hexdigest() == digest


def test_a_delay_sweep_is_bit_identical_to_the_locked_one(tmp_path):
    cosim("sweep", SSP, "--vary", "fwd_delay.delay,bwd_delay.delay=0:5:0.5", "--out", tmp_path)
    digest = hashlib.sha256((tmp_path / "sweep.csv").read_bytes()).hexdigest()
    # Locked with its header naming the axis `fwd_delay.delay=bwd_delay.delay` (both set to each
    # value); with the older `+` in the header the same bytes hashed to 49ddc156...
    assert digest == "6953467c4ff58817172116edcd96a266c0e1c4ed779f46e86c94a67b7a3ec55f"
