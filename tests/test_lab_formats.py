"""Formats labs export: OpenSim TRC and Vicon Nexus CSV, each written here by an independent minimal writer
from the sample specimen's C3D data, must give that C3D's angles; frame columns are checked; the same trial
as NDI binary, First Principles text and C3D gives the same table; old NDI exports, rig files, and the NDI
files that hold no markers."""

import re

import numpy as np
import pytest

import ankle_kin as ak
from ankle_kin.config import load_session
from ankle_kin.errors import AnkleKinError
from ankle_kin.io import read_trial
from ankle_kin.io.ndi_binary import write_ndi_binary
from ankle_kin.io.ndi_text import format_ndi_text
from ankle_kin.pipeline import process
from ankle_kin.simulate import write_ankle_specimen

from conftest import angles_close, edit_session


def _cell(v: float) -> str:
    return "" if np.isnan(v) else repr(float(v))


def write_trc(path, labels, xyz, rate, units="mm", blank_line=True, short_rows=False):
    """A minimal OpenSim TRC writer (PathFileType 4)."""
    scale = {"mm": 1.0, "m": 1e-3}[units]
    F, M = xyz.shape[:2]
    lines = [f"PathFileType\t4\t(X/Y/Z)\t{path.name}",
             "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames",
             f"{rate:g}\t{rate:g}\t{F}\t{M}\t{units}\t{rate:g}\t1\t{F}",
             "Frame#\tTime\t" + "\t".join(f"{lab}\t\t" for lab in labels),
             "\t\t" + "\t".join(f"X{i + 1}\tY{i + 1}\tZ{i + 1}" for i in range(M))]
    if blank_line:
        lines.append("")
    for f in range(F):
        cells = [str(f + 1), f"{f / rate:.5f}"] + [_cell(v * scale) for v in xyz[f].reshape(-1)]
        while short_rows and cells and cells[-1] == "":
            cells.pop()
        lines.append("\t".join(cells))
    path.write_text("\n".join(lines) + "\n")


def write_nexus(path, labels, xyz, rate, subject="Subj", devices=True):
    """A minimal Vicon Nexus trajectory CSV writer, with a Devices block before it."""
    F, M = xyz.shape[:2]
    lines = []
    if devices:
        lines += ["Devices", "1000", ",,Imported AMTI,,", "Frame,Sub Frame,Fx,Fy,Fz", ",,N,N,N"]
        lines += [f"{f + 1},{s},1.0,2.0,3.0" for f in range(3) for s in range(10)] + [""]
    lines += ["Trajectories", f"{rate:g}", ",," + ",".join(f"{subject}:{lab},," for lab in labels),
              "Frame,Sub Frame," + ",".join("X,Y,Z" for _ in labels), ",," + ",".join("mm,mm,mm" for _ in labels)]
    lines += [f"{f + 1},0," + ",".join(_cell(v) for v in xyz[f].reshape(-1)) for f in range(F)]
    path.write_text("\n".join(lines) + "\n\n")


@pytest.mark.parametrize("fmt", ["trc", "trc_m", "trc_short", "nexus"])
def test_lab_exports_give_the_c3ds_angles(specimen, fmt):
    c3d = read_trial(specimen / "walk_01.c3d")
    if fmt.startswith("trc"):
        name = "walk_01x.trc"
        write_trc(specimen / name, c3d.labels, c3d.xyz, c3d.rate_hz, units="m" if fmt == "trc_m" else "mm",
                  blank_line=fmt != "trc_short", short_rows=fmt == "trc_short")
    else:
        name = "walk_01x.csv"
        write_nexus(specimen / name, c3d.labels, c3d.xyz, c3d.rate_hz)
    other = read_trial(specimen / name)
    assert other.format == ("trc" if fmt.startswith("trc") else "vicon-nexus-csv")
    assert other.n_frames == c3d.n_frames and other.rate_hz == c3d.rate_hz
    np.testing.assert_array_equal(np.isnan(other.xyz), np.isnan(c3d.xyz))
    np.testing.assert_allclose(other.xyz, c3d.xyz, atol=1e-9 if fmt != "trc_m" else 1e-6, equal_nan=True)
    result = ak.process(edit_session(specimen, trials=["walk_01.c3d", name]))
    a, b = result.tables["walk_01"], result.tables[name[:-4]]
    for c in ("alpha_deg", "beta_deg", "gamma_deg", "theta_deg"):
        np.testing.assert_allclose(a[c], b[c], atol=0.002, equal_nan=True)


@pytest.mark.parametrize("frames,expected", [
    ([1, 2, 4, 3, 5], "frame numbers do not increase (frame 3 follows 4 at data row 4)"),
    ([1, 2, 2, 3, 4], "frame numbers do not increase (frame 2 follows 2 at data row 3)"),
])
def test_shuffled_or_repeated_frames_are_refused(tmp_path, frames, expected):
    from ankle_kin.io.ndi_text import format_ndi_text

    xyz = np.arange(5 * 3 * 3, dtype=float).reshape(5, 3, 3)
    text = format_ndi_text(["A", "B", "C"], xyz, 100.0).splitlines()
    header = next(i for i, line in enumerate(text) if line.startswith("Frame"))
    for k, f in enumerate(frames):
        cells = text[header + 1 + k].split(",")
        cells[0] = str(f)
        text[header + 1 + k] = ",".join(cells)
    (tmp_path / "t.csv").write_text("\n".join(text) + "\n")
    with pytest.raises(ak.AnkleKinError, match="^" + __import__("re").escape(f"{tmp_path / 't.csv'}: {expected}")):
        read_trial(tmp_path / "t.csv", units="mm")
    text[header + 3] = "2.5" + text[header + 3][text[header + 3].index(","):]
    (tmp_path / "t.csv").write_text("\n".join(text) + "\n")
    with pytest.raises(ak.AnkleKinError, match="has a frame number that is not a whole number"):
        read_trial(tmp_path / "t.csv", units="mm")


def test_same_trial_as_n3d_csv_and_c3d_gives_the_same_table(tmp_path):
    write_ankle_specimen(tmp_path, seed=3, noise_mm=0.1, frames=300)
    trial = read_trial(tmp_path / "walk_01.c3d")
    (tmp_path / "walk_01_fp.csv").write_text(format_ndi_text(trial.labels, trial.xyz, trial.rate_hz))
    write_ndi_binary(tmp_path / "walk_01_ndi.n3d", trial.xyz, trial.rate_hz)
    edit_session(tmp_path, trials=["walk_01.c3d", "walk_01_fp.csv",
                                   {"file": "walk_01_ndi.n3d", "marker_names": trial.labels}])
    result = process(load_session(tmp_path / "session.yaml"))
    base = result.tables["walk_01"]
    angles_close(base, result.tables["walk_01_fp"], atol=1e-6)  # the text holds the float32 values exactly
    angles_close(base, result.tables["walk_01_ndi"], atol=1e-6)  # NDI binary is float32 too
    assert (result.tables["walk_01_ndi"]["frame"] == base["frame"]).all()


def test_session_marker_names_apply_to_every_binary_trial(tmp_path):
    write_ankle_specimen(tmp_path, seed=4, frames=100)
    trial = read_trial(tmp_path / "walk_01.c3d")
    write_ndi_binary(tmp_path / "w.n3d", trial.xyz, trial.rate_hz)
    edit_session(tmp_path, trials=["w.n3d"], marker_names=trial.labels)
    table = process(load_session(tmp_path / "session.yaml")).tables["w"]
    assert table["theta_deg"].notna().sum() == 100 - 17


def test_6d_and_odau_files_are_refused(tmp_path):
    for subitems, kind in ((7, "6D rigid-body (Euler)"), (8, "ODAU voltage"), (13, "6D rigid-body (matrix)")):
        head = bytearray(256)
        head[0] = 32
        head[1:3] = np.int16(2).tobytes()
        head[3:5] = np.int16(subitems).tobytes()
        head[5:9] = np.int32(3).tobytes()
        path = tmp_path / f"r{subitems}.n3d"
        path.write_bytes(bytes(head) + np.zeros(2 * subitems * 3, "<f4").tobytes())
        with pytest.raises(AnkleKinError, match=re.escape(kind) + ".*export the raw 3D marker data"):
            read_trial(path, marker_names=["a", "b"])


def test_old_ndi_ascii_export(tmp_path):
    path = tmp_path / "C#001.txt"
    path.write_text("Input File: C:\\feb28\\C#001.ABC\nFile Type: 32\nNumber of Items: 2\nNumber of Subitems: 3\n"
                    "Number of Frames: 3\nFrequency: 50.000000\n::START\n"
                    "Frame, 1-1, 1-2, 1-3, 2-1, 2-2, 2-3\n"
                    "0, 135.12, -32.14, 12.32, 1.03, 783.32, 378.88\n"
                    "1, 135.10, -32.10, 12.30, -3.697314e+28, -3.697314e+28, -3.697314e+28\n"
                    "2 135.00 -32.00 12.00 1.00 783.00 378.00\n")
    trial = read_trial(path)
    assert trial.labels == ["1", "2"] and trial.rate_hz == 50 and trial.frames.tolist() == [0, 1, 2]
    assert np.isnan(trial.xyz[1, 1]).all() and trial.xyz[2, 1, 1] == 783.0
    assert read_trial(path, marker_names=["tip", "base"]).labels == ["tip", "base"]


def test_rig_file_as_the_geometry(tmp_path):
    write_ankle_specimen(tmp_path, seed=5, frames=100)
    from ankle_kin.simulate import AnkleSpecimen

    spec = AnkleSpecimen()
    rows = "\n".join(f"{i + 1}   {x:.6f}   {y:.6f}   {z:.6f}   1" for i, (x, y, z) in enumerate(spec.foot_V + 7.0))
    (tmp_path / "foot.rig").write_text(f"         Marker Description File\nReal 3D\n 3       ;Number of markers\n"
                                       f"1      ;Number of different views\nFront\n"
                                       f"Marker       X          Y         Z      Views\n{rows}\n")
    base = process(load_session(tmp_path / "session.yaml"))
    edit_session(tmp_path, rigid_bodies={"shank": list(spec.shank_labels),
                                         "foot": {"markers": list(spec.foot_labels), "rig": "foot.rig"},
                                         "probe": ["PR1", "PR2", "PR3"]})
    rigged = process(load_session(tmp_path / "session.yaml"))
    angles_close(base.tables["walk_01"], rigged.tables["walk_01"], atol=0.002)
    assert rigged.record["bodies"]["foot"]["geometry_trials"] == ["foot.rig"]


def test_inspect_shows_what_is_in_a_trial(specimen, cli, tmp_path):
    import json

    rc, out, _ = cli("inspect", specimen / "walk_01.c3d", "--json")
    assert rc == 0
    info = json.loads(out)
    assert set(info) >= {"format", "frames", "rate_hz", "units", "first_frame", "labels", "warnings", "markers"}
    assert info["format"] == "c3d" and info["frames"] == 400 and info["first_frame"] == 1 and info["units"] == "mm"
    sh3 = info["markers"]["SH3"]
    trial = read_trial(specimen / "walk_01.c3d")
    seen = np.isfinite(trial.xyz[:, trial.labels.index("SH3"), 0])
    assert sh3["valid_frac"] == pytest.approx(seen.mean()) and sh3["longest_gap"] == 20
    np.testing.assert_allclose(sh3["mean_mm"], np.nanmean(trial.xyz[:, trial.labels.index("SH3")], axis=0), atol=1e-3)
    rc, out, _ = cli("inspect", specimen / "walk_02.csv")
    assert rc == 0 and out.startswith(f"{specimen / 'walk_02.csv'}: ndi-text, 400 frames at 100 Hz") and "FT3" in out
    rc, _, err = cli("inspect", tmp_path / "nope.c3d")
    assert rc == 1 and "trial file not found" in err


@pytest.mark.parametrize("variant", ["utf16", "decimal_comma"])
def test_excel_resaved_ndi_exports_give_the_same_angles(specimen, variant):
    """Excel's "Unicode Text" (UTF-16 with a BOM, tab) and European CSV (semicolons, decimal commas)."""
    text = (specimen / "walk_02.csv").read_text()
    if variant == "utf16":
        (specimen / "walk_02x.txt").write_bytes(text.replace(",", "\t").encode("utf-16"))
        name = "walk_02x.txt"
    else:
        lines = text.splitlines()
        header = next(i for i, line in enumerate(lines) if line.startswith("Frame"))
        body = [line.replace(",", ";").replace(".", ",") for line in lines[header:]]
        (specimen / "walk_02x.csv").write_text("\n".join(lines[:header] + body) + "\n")
        name = "walk_02x.csv"
    a, b = read_trial(specimen / "walk_02.csv"), read_trial(specimen / name)
    assert b.source == specimen / name and b.n_frames == a.n_frames
    np.testing.assert_allclose(b.xyz, a.xyz, atol=1e-9, equal_nan=True)
    result = ak.process(edit_session(specimen, trials=["walk_02.csv", name]))
    for c in ("alpha_deg", "beta_deg", "gamma_deg", "theta_deg"):
        np.testing.assert_allclose(result.tables["walk_02"][c], result.tables[name[:-4]][c], atol=0.002,
                                   equal_nan=True)


def test_decimal_commas_in_tab_files_and_rows_without_decimals(specimen):
    text = (specimen / "walk_02.csv").read_text()
    lines = text.splitlines()
    header = next(i for i, line in enumerate(lines) if line.startswith("Frame"))
    body = [line.replace(",", "\t").replace(".", ",") for line in lines[header:]]
    body[1] = "\t".join(["1"] + ["MISSING"] * (len(body[1].split("\t")) - 1))  # a first row with no decimals
    (specimen / "eu.txt").write_bytes("\n".join(lines[:header] + body).encode("utf-16"))
    a, b = read_trial(specimen / "walk_02.csv"), read_trial(specimen / "eu.txt")
    assert np.isnan(b.xyz[0]).all()
    np.testing.assert_allclose(b.xyz[1:], a.xyz[1:], atol=1e-9, equal_nan=True)


@pytest.mark.parametrize("case,expected", [
    ("trc_names_misplaced", "the TRC header names 4 markers, NumMarkers says 3"),  # OpenSim: names in order
    ("trc_names_short", "the TRC header names 2 markers, NumMarkers says 3"),
    ("nexus_blank_label", "names row has no name over the triple in column 6"),
    ("nexus_sub_frames", "has sub frames"),
    ("nexus_empty", "the Trajectories block has no data rows"),
])
def test_malformed_lab_exports_are_one_line_errors(tmp_path, case, expected):
    xyz = np.arange(4 * 3 * 3, dtype=float).reshape(4, 3, 3) + 100
    if case.startswith("trc"):
        path = tmp_path / "t.trc"
        write_trc(path, ["A", "B", "C"], xyz, 100.0)
        lines = path.read_text().splitlines()
        lines[3] = "Frame#\tTime\tA\tD\t\tB\t\tC" if case == "trc_names_misplaced" else "Frame#\tTime\tA\t\t\tB\t\t"
        path.write_text("\n".join(lines) + "\n")
    else:
        path = tmp_path / "t.csv"
        write_nexus(path, ["A", "B", "C"], xyz, 100.0, devices=False)
        lines = path.read_text().splitlines()
        if case == "nexus_blank_label":
            lines[2] = ",,Subj:A,,,,,,Subj:C,,"
        elif case == "nexus_sub_frames":
            lines[6] = lines[6].split(",", 2)[0] + ",1," + lines[6].split(",", 2)[2]
        else:
            lines = lines[:5]
        path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ak.AnkleKinError, match=expected):
        read_trial(path, units="mm")


def test_nexus_without_a_sub_frame_column(tmp_path):
    xyz = np.arange(4 * 3 * 3, dtype=float).reshape(4, 3, 3) + 100
    path = tmp_path / "t.csv"
    write_nexus(path, ["A", "B", "C"], xyz, 100.0, devices=False)
    lines = [line.replace(",,", ",", 1) if k == 2 else line for k, line in enumerate(path.read_text().splitlines())]
    lines[3], lines[4] = lines[3].replace("Frame,Sub Frame,", "Frame,"), lines[4][1:]
    lines[5:9] = [line.replace(",0,", ",", 1) for line in lines[5:9]]
    path.write_text("\n".join(lines) + "\n")
    trial = read_trial(path)
    assert trial.labels == ["Subj:A", "Subj:B", "Subj:C"]
    np.testing.assert_allclose(trial.xyz, xyz)


def read_opensim(path):
    """An OpenSim-style Storage parser: header lines through `endheader`, then a tab-separated table."""
    lines = path.read_text().splitlines()
    end = lines.index("endheader")
    header = dict(line.split("=", 1) for line in lines[1:end] if "=" in line)
    labels = lines[end + 1].split("\t")
    rows = np.array([[float(v) for v in line.split("\t")] for line in lines[end + 2 :]])
    assert rows.shape == (int(header["nRows"]), int(header["nColumns"])) and header["inDegrees"] == "yes"
    return labels, rows


@pytest.mark.parametrize("fmt", ["mot", "sto"])
def test_opensim_motion_export_reads_back(specimen, cli, fmt):
    path = edit_session(specimen, decomposition="jcs", names={"x": "dorsiflexion", "y": "internal_rotation",
                                                                "z": "eversion"})
    rc, out, err = cli("process", path, "--out", specimen / "o", "--format", fmt)
    assert rc == 0, err
    labels, rows = read_opensim(specimen / "o" / f"walk_01.{fmt}")
    assert labels == ["time", "dorsiflexion", "internal_rotation", "eversion", "theta"]
    table = ak.process(path).tables["walk_01"]
    np.testing.assert_allclose(rows[:, 0], table["time_s"], atol=1e-9)
    for k, col in enumerate(["dorsiflexion_deg", "internal_rotation_deg", "eversion_deg", "theta_deg"], start=1):
        np.testing.assert_allclose(rows[:, k], table[col], atol=1e-7, equal_nan=True)
    assert (specimen / "o" / "summary.csv").is_file()


def test_compare_matches_csv_with_parquet_and_has_a_mm_tolerance(specimen, cli):
    assert cli("process", specimen / "session.yaml", "--out", specimen / "c", "-q")[0] == 0
    assert cli("process", specimen / "session.yaml", "--out", specimen / "p", "--format", "parquet", "-q")[0] == 0
    rc, out, _ = cli("compare", specimen / "c", specimen / "p", "--atol-deg", "1e-9")
    assert rc == 0 and "all 3 tables match" in out
    import pandas as pd

    table = pd.read_csv(specimen / "c" / "walk_01.csv")
    table["tx_mm"] += 2e-6
    table.to_csv(specimen / "c" / "walk_01.csv", index=False)
    assert cli("compare", specimen / "c", specimen / "p")[0] == 1
    assert cli("compare", specimen / "c", specimen / "p", "--atol-mm", "1e-5")[0] == 0


def _renumber(path, shift: int) -> int:
    """Add ``shift`` to every frame number of an NDI text export; returns its number of rows."""
    lines = path.read_text().splitlines()
    body = [line.split(",", 1) for line in lines[5:]]
    path.write_text("\n".join(lines[:5] + [f"{int(f) + shift},{rest}" for f, rest in body]) + "\n")
    return len(body)


def test_c3d_export_keeps_a_first_frame_past_65535(specimen, cli):
    """An NDI trial numbered from 100000 (issue 17.10: exported as first frame 34464, read back as 'header says
    31072 frames but the file holds 400'): TRIAL:ACTUAL_START_FIELD keeps it, the header counts 400 frames."""
    import struct
    import warnings

    import ezc3d

    rows = _renumber(specimen / "walk_02.csv", 99_999)
    session = edit_session(specimen, trials=["walk_02.csv"])
    rc, _, err = cli("process", session, "--out", specimen / "o", "--format", "c3d", "-q")
    assert rc == 0 and err == ""
    out = specimen / "o" / "walk_02.c3d"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        trial = read_trial(out)
    assert trial.frames[0] == 100_000 and trial.n_frames == rows == 400
    np.testing.assert_array_equal(trial.frames, np.arange(100_000, 100_400))
    c = ezc3d.c3d(str(out))
    start, end = (c["parameters"]["TRIAL"][k]["value"] for k in ("ACTUAL_START_FIELD", "ACTUAL_END_FIELD"))
    assert (int(start[0]) & 0xFFFF) + (int(start[1]) << 16) == 100_000
    assert (int(end[0]) & 0xFFFF) + (int(end[1]) << 16) == 100_399
    assert c["data"]["points"].shape[2] == 400
    head_first, head_last = struct.unpack("<HH", out.read_bytes()[6:10])
    assert (head_first, head_last) == (65_536 - 400, 65_535)  # 400 frames, as far up as 16 bits go



def test_c3d_export_of_a_trial_numbered_from_0_warns_and_numbers_from_1(specimen, cli):
    """Frame 0 cannot be kept in a C3D (was a TypeError traceback from ezc3d): one warning, also in run.json."""
    import json

    _renumber(specimen / "walk_02.csv", -1)
    session = edit_session(specimen, trials=["walk_02.csv"])
    rc, _, err = cli("process", session, "--out", specimen / "o", "--format", "c3d", "-q")
    message = (f"{specimen / 'o' / 'walk_02.c3d'}: the trial's first frame 0 cannot be kept in a C3D file (its frame "
               "numbers run from 1 to 4294967295); the file numbers the frames from 1: the csv or parquet tables "
               "keep the original numbers")
    assert rc == 0 and err.splitlines() == [f"Warning: {message}"]
    assert json.loads((specimen / "o" / "run.json").read_text())["warnings"] == [message]
    assert read_trial(specimen / "o" / "walk_02.c3d").frames[0] == 1


def test_c3d_export_carries_the_markers_and_the_angles(tmp_path, cli):
    import ezc3d
    from scipy.spatial.transform import Rotation

    from chain import build

    R1 = Rotation.from_euler("XZY", np.linspace(0, 1, 30)[:, None] * [-30, 10, 5], degrees=True)
    R2 = Rotation.from_euler("xyz", np.linspace(0, 1, 30)[:, None] * [15, 0, 0], degrees=True)
    session = build(tmp_path, {"ankle": (R1, np.zeros((30, 3))), "mtp": (R2, np.zeros((30, 3)))}, frames=30)
    rc, _, err = cli("process", session, "--out", tmp_path / "o", "--format", "c3d", "-q")
    assert rc == 0, err
    c = ezc3d.c3d(str(tmp_path / "o" / "walk.c3d"))
    labels = c["parameters"]["POINT"]["LABELS"]["value"]
    assert labels[-2:] == ["ankle_angles", "mtp_angles"]
    assert c["parameters"]["POINT"]["ANGLES"]["value"] == ["ankle_angles", "mtp_angles"]
    points = np.transpose(c["data"]["points"][:3], (2, 1, 0))
    walk = read_trial(tmp_path / "walk.c3d")
    np.testing.assert_allclose(points[:, : len(walk.labels)], walk.xyz, atol=1e-3, equal_nan=True)  # markers
    tables = ak.process(session).tables
    for k, joint in enumerate(("ankle", "mtp")):
        t = tables[f"{joint}/walk"]
        got = points[:, len(walk.labels) + k]
        np.testing.assert_allclose(got, t[["alpha_deg", "beta_deg", "gamma_deg"]].to_numpy(), atol=1e-4,
                                   equal_nan=True)
    assert (tmp_path / "o" / "summary.csv").is_file()


def test_inspect_describes_a_c3d_without_units_and_an_unnamed_n3d(cli, tmp_path):
    """What process refuses to guess, inspect shows with a warning: empty POINT:UNITS (units 'unknown', the
    stored numbers) and an NDI binary file's items without names (item_1, item_2, ...)."""
    import json

    from ankle_kin.io.ndi_binary import write_ndi_binary

    from c3d_writer import write

    rng = np.random.default_rng(3)
    xyz = rng.uniform(-1, 1, (50, 2, 3))  # stored numbers in some unstated unit (metres, say)
    write(tmp_path / "nounits.c3d", ["A", "B"], xyz, 100.0, units="")
    rc, out, err = cli("inspect", tmp_path / "nounits.c3d", "--json")
    info = json.loads(out)
    assert rc == 0 and info["units"] == "unknown"
    assert any("POINT:UNITS is empty: units unknown, showing the numbers as stored" in w for w in info["warnings"])
    np.testing.assert_allclose(info["markers"]["B"]["mean_mm"], xyz[:, 1].mean(axis=0), atol=1e-3)
    rc, out, _ = cli("inspect", tmp_path / "nounits.c3d")
    assert rc == 0 and "units unknown" in out and "mean position (as stored)" in out
    with pytest.raises(ak.AnkleKinError, match="POINT:UNITS is empty, so the marker units cannot be known"):
        read_trial(tmp_path / "nounits.c3d")  # process keeps refusing

    write_ndi_binary(tmp_path / "t.n3d", rng.uniform(-500, 500, (20, 3, 3)), 50.0)
    rc, out, _ = cli("inspect", tmp_path / "t.n3d", "--json")
    info = json.loads(out)
    assert rc == 0 and info["labels"] == ["item_1", "item_2", "item_3"]
    assert any("holds no marker names: its 3 items are shown as item_1" in w for w in info["warnings"])
    with pytest.raises(ak.AnkleKinError, match="list its 3 items in order under `marker_names:`"):
        read_trial(tmp_path / "t.n3d")


def test_inspect_describes_text_files_without_units(cli, tmp_path, specimen):
    """An NDI text export without its Units: line and a TRC with an empty Units cell: inspect shows them
    (units 'unknown', the stored numbers, a warning) as it shows a C3D with empty POINT:UNITS (both were
    refused with 'set `units: mm` in the session file'); reading them to process still refuses."""
    import json

    text = (specimen / "walk_02.csv").read_text()
    (tmp_path / "nounits.csv").write_text("".join(l for l in text.splitlines(True) if not l.startswith("Units")))
    xyz = np.arange(5 * 3 * 3, dtype=float).reshape(5, 3, 3) + 100
    path, lines = _trc_lines(tmp_path, xyz)
    keys, values = lines[1].split("\t"), lines[2].split("\t")
    values[keys.index("Units")] = ""
    path.write_text("\n".join(lines[:2] + ["\t".join(values)] + lines[3:]) + "\n")
    stored = {"nounits.csv": read_trial(specimen / "walk_02.csv").xyz[:, 0], "t.trc": xyz[:, 0]}
    for name, first_marker in stored.items():
        rc, out, err = cli("inspect", tmp_path / name, "--json")
        assert rc == 0, err
        info = json.loads(out)
        assert info["units"] == "unknown" and any("units unknown, showing the numbers as stored" in w
                                                  for w in info["warnings"])
        mean = info["markers"][info["labels"][0]]["mean_mm"]
        np.testing.assert_allclose(mean, np.nanmean(first_marker, axis=0), atol=1e-3)
        with pytest.raises(ak.AnkleKinError, match="so the marker units cannot be known"):
            read_trial(tmp_path / name)


def test_inspect_of_a_point_less_c3d_says_units_unknown(cli, tmp_path):
    from c3d_writer import write

    write(tmp_path / "empty.c3d", [], np.zeros((10, 0, 3)), 100.0, units="")
    rc, out, _ = cli("inspect", tmp_path / "empty.c3d")
    assert rc == 0 and "0 markers" in out and "units unknown" in out and "None" not in out


def test_inspect_of_a_frameless_c3d_prints_no_none(cli, tmp_path):
    """A C3D with markers and no frames: the text says there is no first frame, not 'None'."""
    from c3d_writer import write

    write(tmp_path / "noframes.c3d", ["A", "B"], np.zeros((0, 2, 3)), 100.0)
    rc, out, _ = cli("inspect", tmp_path / "noframes.c3d")
    assert rc == 0 and "0 frames" in out and "None" not in out


def test_inspect_of_a_file_without_a_rate_points_at_its_option(cli, tmp_path, specimen):
    """An NDI text export without a Frequency: line: inspect has no session, so its error names --rate-hz
    (it said 'set `rate_hz` in the session file'); with --rate-hz the file is shown."""
    text = (specimen / "walk_02.csv").read_text()
    (tmp_path / "nofreq.csv").write_text("".join(l for l in text.splitlines(True) if not l.startswith("Frequency")))
    rc, _, err = cli("inspect", tmp_path / "nofreq.csv")
    assert rc == 1 and "--rate-hz" in err and "session file" not in err and "Traceback" not in err, err
    rc, out, _ = cli("inspect", tmp_path / "nofreq.csv", "--rate-hz", "50")
    assert rc == 0 and "at 50 Hz" in out


def test_text_rows_read_text_closes_its_file(tmp_path):
    import gc
    import warnings

    from ankle_kin.io.text_rows import read_text

    (tmp_path / "t.trc").write_text("PathFileType\t4\n")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ResourceWarning)
        assert read_text(tmp_path / "t.trc").startswith("PathFileType")
        gc.collect()
    assert not [w for w in caught if issubclass(w.category, ResourceWarning)]


def _trc_lines(tmp_path, xyz, labels=("A", "B", "C")):
    path = tmp_path / "t.trc"
    write_trc(path, list(labels), xyz, 100.0)
    return path, path.read_text().splitlines()


def test_trc_header_rows_are_read_as_opensim_reads_them(tmp_path):
    """OpenSim's TRCFileAdapter drops empty cells of the metadata rows (its own Rajagopal example data has
    ``100.0\t\t100.0\t\t238...``) and of the names row (names with or without the empty cells after each)."""
    xyz = np.arange(5 * 3 * 3, dtype=float).reshape(5, 3, 3) + 100
    path, lines = _trc_lines(tmp_path, xyz)
    lines[1] = lines[1].replace("\t", "\t\t")
    lines[2] = lines[2].replace("\t", "\t\t")
    lines[3] = "Frame#\tTime\tA\tB\tC"
    path.write_text("\n".join(lines) + "\n")
    trial = read_trial(path)
    assert trial.labels == ["A", "B", "C"] and trial.rate_hz == 100.0 and trial.units == "mm"
    np.testing.assert_array_equal(trial.xyz, xyz)


@pytest.mark.parametrize("empty", ["CameraRate", "DataRate", "Units"])
def test_a_trc_metadata_cell_left_empty_does_not_shift_the_others(tmp_path, empty):
    """One cell per key with one of them empty (an exporter that leaves CameraRate blank): the others keep
    their keys (dropping the empty cell moved CameraRate's value into NumFrames, Units' into ...: 'unknown
    TRC Units '100.0''); an empty DataRate or Units is then not given (the session's rate or units)."""
    xyz = np.arange(5 * 3 * 3, dtype=float).reshape(5, 3, 3) + 100
    path, lines = _trc_lines(tmp_path, xyz)
    keys, values = lines[1].split("\t"), lines[2].split("\t")
    values[keys.index(empty)] = ""
    lines[2] = "\t".join(values)
    path.write_text("\n".join(lines) + "\n")
    trial = read_trial(path, units="cm", rate_hz=50.0)
    assert trial.labels == ["A", "B", "C"] and trial.claimed_frames == 5
    assert trial.rate_hz == (50.0 if empty == "DataRate" else 100.0)
    np.testing.assert_array_equal(trial.xyz, xyz * (10.0 if empty == "Units" else 1.0))


def test_trc_with_fewer_rows_than_numframes_warns(tmp_path):
    xyz = np.arange(5 * 3 * 3, dtype=float).reshape(5, 3, 3) + 100
    path, lines = _trc_lines(tmp_path, xyz)
    path.write_text("\n".join(lines[:-2]) + "\n")  # the last two data rows lost
    with pytest.warns(ak.AnkleKinWarning, match="truncated: NumFrames says 5 frames but the file holds 3 data rows"):
        trial = read_trial(path)
    assert trial.n_frames == 3 and trial.claimed_frames == 5


def test_a_comma_delimited_trc_says_so(tmp_path):
    xyz = np.arange(5 * 3 * 3, dtype=float).reshape(5, 3, 3) + 100
    path, lines = _trc_lines(tmp_path, xyz)
    path.write_text("\n".join(line.replace("\t", ",") for line in lines) + "\n")
    with pytest.raises(ak.AnkleKinError, match=r"t\.trc: the TRC file is comma-separated, but TRC columns are "
                       "separated by tabs"):
        read_trial(path)
