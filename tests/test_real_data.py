"""The real recordings in ../shared/data (skipped when absent): the whole method on a real shank and foot."""


import numpy as np
import pytest
import yaml

from ankle_kin.config import load_session
from ankle_kin.pipeline import process

from conftest import angles_close, shared

ENCODINGS = ["Eb015pi.c3d", "Eb015pr.c3d", "Eb015vi.c3d", "Eb015vr.c3d", "Eb015si.c3d"]


def session_for(tmp_path, trials):
    """A session over real trials: right shank RSK1-4 (A), right foot RFT1-3 (B); V from fixed points in A."""
    data = {
        "specimen": "Eb015",
        "rigid_bodies": {"shank": ["RSK1", "RSK2", "RSK3", "RSK4"], "foot": ["RFT1", "RFT2", "RFT3"]},
        "reference": "shank", "moving": "foot",
        "virtual_points": {"P": [40.0, -350.0, 0.0], "Q": [-40.0, -350.0, 0.0], "R": [0.0, -250.0, 30.0]},
        "neutral": "first",
        "trials": [str(t) for t in trials],
    }
    path = tmp_path / "session.yaml"
    path.write_text(yaml.safe_dump(data))
    return process(load_session(path))


# the wand-mounted shank markers of this gait trial move on the skin: residuals above 1 mm are real
pytestmark = pytest.mark.filterwarnings("ignore:.*fit residual above 1 mm")


def test_real_trial_runs_and_is_plausible(tmp_path):
    result = session_for(tmp_path, [shared("c3dorg/sample_01/Eb015pi.c3d")])
    table = result.tables["Eb015pi"]
    assert len(table) == 450 and table["frame"].iloc[0] == 1
    assert table["theta_deg"].notna().mean() > 0.9
    assert table["theta_deg"].iloc[0] == pytest.approx(0, abs=1e-6)  # neutral: first valid frame
    # a walking ankle moves tens of degrees, and the clusters are rigid to about a millimetre
    assert 10 < table["theta_deg"].max() < 90
    assert np.nanmedian(table["reference_rms_mm"]) < 3 and np.nanmedian(table["moving_rms_mm"]) < 3


def test_real_trial_in_five_binary_encodings_gives_the_same_angles(tmp_path):
    paths = [shared(f"c3dorg/sample_01/{n}") for n in ENCODINGS]
    result = session_for(tmp_path, paths)
    base = result.tables["Eb015pi"]
    for name in ENCODINGS[1:]:
        angles_close(base, result.tables[name[:-4]], atol=0.001)
