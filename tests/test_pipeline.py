"""End to end on synthetic specimens: ground truth, the paper's slips, and invariances."""

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy.spatial.transform import Rotation

from ankle_kin.config import load_session
from ankle_kin.io import read_trial
from ankle_kin.io.c3d import write_c3d
from ankle_kin.io.ndi_text import format_ndi_text
from ankle_kin.pipeline import TABLE_COLUMNS, process
from ankle_kin.simulate import write_ankle_specimen

from conftest import ANGLES, angles_close, edit_session

TRIALS = ["walk_01", "walk_02"]


def run(folder: Path, **changes):
    if changes:
        edit_session(folder, **changes)
    return process(load_session(folder / "session.yaml"))


def truth(folder: Path, stem: str) -> pd.DataFrame:
    return pd.read_csv(folder / "truth" / f"{stem}.csv")


def max_truth_error(table: pd.DataFrame, true: pd.DataFrame) -> float:
    ok = table["theta_deg"].notna().to_numpy()
    return max(float(np.abs(table[c].to_numpy()[ok] - true[c].to_numpy()[ok]).max()) for c in ANGLES)


def rewrite_files(folder: Path, transform, units: str = "mm") -> None:
    """Apply ``transform`` (F, M, 3) -> (F, M, 3) to every trial of a specimen folder, in place."""
    for path in sorted(folder.iterdir()):
        if path.suffix not in (".c3d", ".csv"):
            continue
        trial = read_trial(path)
        xyz = transform(trial.xyz)
        if path.suffix == ".c3d":
            write_c3d(path, trial.labels, xyz, trial.rate_hz, units=units)
        else:
            path.write_text(format_ndi_text(trial.labels, xyz, trial.rate_hz, units=units, frames=trial.frames))


def test_noise_free_specimen_matches_ground_truth(specimen):
    result = run(specimen)
    for stem in TRIALS:
        table = result.tables[stem]
        assert list(table.columns) == TABLE_COLUMNS
        assert len(table) == 400 and table["frame"].tolist() == list(range(1, 401))
        np.testing.assert_allclose(table["time_s"], np.arange(400) / 100.0)
        assert max_truth_error(table, truth(specimen, stem)) < 0.002
        # theta is the helical angle in [0, 180]
        assert table["theta_deg"].min() >= 0 and table["theta_deg"].max() <= 180


def test_gaps_give_nan_rows_with_a_reason(specimen):
    table = run(specimen).tables["walk_01"]
    g = 100
    foot_gap = table.iloc[g : g + 12]
    assert foot_gap[ANGLES].isna().all().all()
    assert (foot_gap["status"] == "moving: 2 of 3 markers visible").all()
    shank_three = table.iloc[2 * g : 2 * g + 20]  # 3 of 4 shank markers: still fitted
    assert shank_three["theta_deg"].notna().all() and (shank_three["reference_markers"] == 3).all()
    shank_gap = table.iloc[3 * g : 3 * g + 5]
    assert (shank_gap["status"] == "reference: 2 of 4 markers visible").all()
    assert shank_gap["theta_deg"].isna().all()
    assert (table["status"] == "ok").sum() == 400 - 12 - 5


def test_shank_sway_leaks_into_the_papers_global_form_only(specimen):
    relative = run(specimen).tables["walk_01"]
    paper = run(specimen, net_rotation="paper").tables["walk_01"]
    true = truth(specimen, "walk_01")
    assert max_truth_error(relative, true) < 0.002
    assert max_truth_error(paper, true) > 1.0  # the sway (several degrees) shows up in the paper's form


def test_papers_form_equals_relative_when_the_shank_is_still(tmp_path):
    write_ankle_specimen(tmp_path, seed=2, sway_scale=0.0)
    relative = run(tmp_path).tables["walk_01"]
    paper = run(tmp_path, net_rotation="paper").tables["walk_01"]
    # in paper mode a frame with the shank hidden still has an angle; compare where both have one
    both = relative["theta_deg"].notna()
    angles_close(relative[both], paper[both], atol=1e-6)


def test_neutral_forms_agree_when_the_motion_starts_at_neutral(specimen):
    static = run(specimen).tables["walk_02"]
    first = run(specimen, neutral="first").tables["walk_02"]
    frame = run(specimen, neutral={"frame": 1}).tables["walk_02"]
    angles_close(static, first, atol=0.002)
    angles_close(first, frame, atol=1e-9)


def test_point_forms_agree(specimen):
    base = run(specimen)
    R_A = base.record["virtual_points_A_mm"]["R"]["xyz_A_mm"]
    mixed = run(specimen, virtual_points={
        "P": {"trial": "digitize_P.c3d"},
        "Q": {"trial": "static.c3d", "marker": "MED_MALL"},
        "R": R_A,
    })
    for stem in TRIALS:
        angles_close(base.tables[stem], mixed.tables[stem], atol=0.002)


def test_fit_eq1_gives_the_same_answer_on_noise_free_data(specimen):
    table = run(specimen, fit="eq1").tables["walk_01"]
    # eq. 1 needs the first three markers; SH3 is hidden for 20 frames
    assert table.iloc[200:220]["theta_deg"].isna().all()
    assert max_truth_error(table, truth(specimen, "walk_01")) < 0.002


def test_virtual_points_are_rotated_into_A(specimen):
    """^A P = R_G_A^T (^G P - ^G A): the recovered points equal the constructed ones in A."""
    from ankle_kin.simulate import AnkleSpecimen

    spec = AnkleSpecimen()
    rec = run(specimen).record
    R_A_V = np.array(rec["R_A_V"])
    O_A = np.array(rec["O_A_mm"])
    for name in "PQR":
        p_A = np.array(rec["virtual_points_A_mm"][name]["xyz_A_mm"])
        np.testing.assert_allclose(R_A_V.T @ (p_A - O_A), getattr(spec, f"{name}_V"), atol=2e-3)
        assert rec["virtual_points_A_mm"][name]["spread_rms_mm"] < 1e-3


@pytest.mark.parametrize("seed", [0, 7])
def test_moving_the_whole_lab_changes_nothing(tmp_path, seed):
    write_ankle_specimen(tmp_path / "a", seed=seed, noise_mm=0.1)
    write_ankle_specimen(tmp_path / "b", seed=seed, noise_mm=0.1)
    R = Rotation.random(random_state=seed).as_matrix()
    t = np.array([1500.0, -800.0, 300.0])
    rewrite_files(tmp_path / "b", lambda xyz: xyz @ R.T + t)
    a, b = run(tmp_path / "a"), run(tmp_path / "b")
    for stem in TRIALS:
        angles_close(a.tables[stem], b.tables[stem], atol=0.002)


def test_mm_and_m_give_the_same_angles(tmp_path):
    write_ankle_specimen(tmp_path / "mm", seed=3, noise_mm=0.1)
    write_ankle_specimen(tmp_path / "m", seed=3, noise_mm=0.1, text_units="m")
    rewrite_files(tmp_path / "m", lambda xyz: xyz, units="m")
    assert read_trial(tmp_path / "m" / "walk_01.c3d").units == "m"
    a, b = run(tmp_path / "mm"), run(tmp_path / "m")
    for stem in TRIALS:
        angles_close(a.tables[stem], b.tables[stem], atol=0.002)


def test_c3d_and_text_export_of_the_same_data_agree(specimen):
    trial = read_trial(specimen / "walk_01.c3d")
    (specimen / "walk_01_text.tsv").write_text(
        format_ndi_text(trial.labels, trial.xyz, trial.rate_hz, delimiter="\t", frames=trial.frames))
    result = run(specimen, trials=["walk_01.c3d", "walk_01_text.tsv"])
    angles_close(result.tables["walk_01"], result.tables["walk_01_text"], atol=1e-6)


@pytest.mark.filterwarnings("ignore:.*virtual point . is unsteady")  # 0.15 mm noise, 137 mm probe lever
def test_marker_order_does_not_change_the_angles(tmp_path):
    write_ankle_specimen(tmp_path, seed=4, noise_mm=0.15)
    base = run(tmp_path)
    shuffled = run(tmp_path, rigid_bodies={"shank": ["SH3", "SH1", "SH4", "SH2"], "foot": ["FT2", "FT3", "FT1"],
                                          "probe": ["PR1", "PR2", "PR3"]})
    for stem in TRIALS:
        angles_close(base.tables[stem], shuffled.tables[stem], atol=1e-6)


def test_noisy_specimen_stays_close_to_truth(tmp_path):
    write_ankle_specimen(tmp_path, seed=5, noise_mm=0.1)
    result = run(tmp_path)
    err = max_truth_error(result.tables["walk_01"], truth(tmp_path, "walk_01"))
    assert 0.005 < err < 1.0  # noise shows, and stays sub-degree
    assert 0.03 < np.nanmedian(result.tables["walk_01"]["moving_rms_mm"]) < 0.2


def test_process_writes_tables_and_run_record(specimen, tmp_path):
    out = tmp_path / "out"
    result = process(specimen / "session.yaml")
    result.write(out, "csv")
    names = sorted(p.name for p in out.iterdir())
    assert names == ["run.json", "summary.csv", "walk_01.csv", "walk_02.csv"]
    rec = json.loads((out / "run.json").read_text())
    assert {"versions", "inputs", "virtual_points_A_mm", "O_A_mm", "R_A_V", "neutral", "trials"} <= set(rec)
    assert [i["file"] for i in rec["inputs"]] == [
        "digitize_P.c3d", "digitize_Q.c3d", "digitize_R.c3d", "static.c3d", "walk_01.c3d", "walk_02.csv"]
    assert all(len(i["sha256"]) == 64 for i in rec["inputs"])
    assert rec["trials"][0]["valid_frames"] == 383
    back = pd.read_csv(out / "walk_01.csv")
    angles_close(back, result.tables["walk_01"], atol=1e-7)


def test_parquet_output(specimen, tmp_path):
    process(specimen / "session.yaml").write(tmp_path / "pq", "parquet")
    table = pd.read_parquet(tmp_path / "pq" / "walk_01.parquet")
    assert list(table.columns) == TABLE_COLUMNS and len(table) == 400
