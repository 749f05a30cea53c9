"""Regenerate sample_data/: `ankle-kin simulate ankle sample_data` with no noise, so that the ground truth
in sample_data/truth/ can be checked to float32 precision. `make sample-data` runs this."""

import sys
from pathlib import Path

from ankle_kin.cli import app

SAMPLE_ARGS = ["simulate", "ankle", "--seed", "0", "--noise-mm", "0", "--tip-error-mm", "0"]

if __name__ == "__main__":
    out = Path(__file__).resolve().parents[1] / "sample_data"
    sys.exit(app([*SAMPLE_ARGS[:2], str(out), *SAMPLE_ARGS[2:]], standalone_mode=True))
