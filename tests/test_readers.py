"""Readers: NDI First Principles text exports and C3D, synthetic variants and the real files."""

import re
import warnings

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import ankle_kin as ak
from ankle_kin.errors import AnkleKinWarning, MarkerNotFoundError, TrialReadError
from ankle_kin.io import read_trial
from ankle_kin.io.c3d import write_c3d
from ankle_kin.io.ndi_text import read_ndi_text

from conftest import shared

HEADER = "Number of frames: 3\nFrequency: 50\nUnits: mm\n\n"


def write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_real_first_principles_export():
    trial = read_trial(shared("optotrak-fp/test_optotrak.tsv"))
    assert trial.labels == ["Beam1", "Beam2"]
    assert trial.xyz.shape == (10, 2, 3) and trial.rate_hz == 50 and trial.units == "mm"
    assert trial.frames.tolist() == list(range(1, 11))
    np.testing.assert_allclose(trial.xyz[0, 0], [486.618957520, -560.735656738, -2618.344970703])
    np.testing.assert_allclose(trial.time_s[-1], 9 / 50)


@pytest.mark.parametrize("delim", ["\t", ",", ";"])
@pytest.mark.parametrize("trailing", [True, False])
def test_text_delimiters_and_trailing_delimiter(tmp_path, delim, trailing):
    end = delim if trailing else ""
    rows = ["Frame", "M1 x", "M1 y", "M1 z", "M2 X", "M2 Y", "M2 Z"]
    lines = [delim.join(rows) + end]
    for f in (1, 2, 3):
        lines.append(delim.join([str(f)] + [f"{f * 10 + k}.5" for k in range(6)]) + end)
    path = write(tmp_path, "t.txt", HEADER + "\n".join(lines) + "\n")
    trial = read_ndi_text(path)
    assert trial.labels == ["M1", "M2"]
    np.testing.assert_allclose(trial.xyz[1, 1], [23.5, 24.5, 25.5])


def test_text_missing_forms(tmp_path):
    text = HEADER + (
        "Frame,A x,A y,A z,B x,B y,B z,\n"
        "1,,,,1,2,3,\n"
        "2,NaN,NaN,NaN,1,2,3,\n"
        "3,MISSING,missing,Missing,-3.697314e+28,-3.697314e+28,-3.697314e+28,\n"
    )
    trial = read_trial(write(tmp_path, "m.csv", text))
    assert np.isnan(trial.xyz[:, 0]).all()
    assert np.isnan(trial.xyz[2, 1]).all() and np.isfinite(trial.xyz[:2, 1]).all()


def test_text_units_and_rate_from_the_session_when_the_file_is_silent(tmp_path):
    path = write(tmp_path, "n.csv", "Frame,A x,A y,A z\n5,1,2,3\n6,1,2,3\n")
    with pytest.raises(TrialReadError, match=r"n\.csv: the file has no 'Units:' line.*set `units: mm`"):
        read_trial(path, rate_hz=100)
    with pytest.raises(TrialReadError, match="no 'Frequency:' line"):
        read_trial(path, units="mm")
    trial = read_trial(path, units="m", rate_hz=200)
    np.testing.assert_allclose(trial.xyz[0, 0], [1000, 2000, 3000])
    assert trial.frames.tolist() == [5, 6] and trial.time_s.tolist() == [0, 0.005]


def test_text_units_header_wins_and_is_converted(tmp_path):
    path = write(tmp_path, "u.csv", "Frequency: 10\nUnits: cm\n\nFrame,A x,A y,A z\n1,1,2,3\n")
    np.testing.assert_allclose(read_trial(path, units="m").xyz[0, 0], [10, 20, 30])


def test_text_garbage_is_a_clear_error(tmp_path):
    with pytest.raises(TrialReadError, match="malformed data rows"):
        read_trial(write(tmp_path, "g.csv", HEADER + "Frame,A x,A y,A z\n1,1,abc,3\n"))
    with pytest.raises(TrialReadError, match="no 'Frame' column header"):
        read_trial(write(tmp_path, "h.csv", "hello world\n1,2,3\n"))
    with pytest.raises(TrialReadError, match="lacks an x, y or z column"):
        read_trial(write(tmp_path, "i.csv", HEADER + "Frame,A x,A y\n1,1,2\n"))


@pytest.mark.parametrize("units,scale", [("mm", 1.0), ("cm", 10.0), ("m", 1000.0)])
def test_c3d_units_rate_labels_frames(tmp_path, units, scale):
    xyz = np.arange(2 * 3 * 3, dtype=float).reshape(2, 3, 3) * 100.0
    xyz[1, 2] = np.nan
    path = tmp_path / "t.c3d"
    write_c3d(path, ["A", "B", "C"], xyz, 250.0, units=units, first_frame=7)
    trial = read_trial(path)
    assert trial.labels == ["A", "B", "C"] and trial.rate_hz == 250.0 and trial.units == units
    assert trial.frames.tolist() == [7, 8]
    np.testing.assert_allclose(trial.xyz, xyz, rtol=1e-6, atol=1e-3)
    assert np.isnan(trial.xyz[1, 2]).all()



def _c3d_frame_words(path):
    """Independent of the reader: the header's 1-based first and last frame words, and TRIAL:ACTUAL_START_FIELD
    / ACTUAL_END_FIELD as ezc3d reads them (two int16 words, low then high)."""
    import struct

    import ezc3d

    first, last = struct.unpack("<HH", path.read_bytes()[6:10])
    c = ezc3d.c3d(str(path))
    trial = c["parameters"].get("TRIAL", {})
    start, end = ((int(trial[k]["value"][0]) & 0xFFFF) + ((int(trial[k]["value"][1]) & 0xFFFF) << 16)
                  if k in trial else None for k in ("ACTUAL_START_FIELD", "ACTUAL_END_FIELD"))
    return first, last, start, end, c["data"]["points"].shape[2]


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(first=st.integers(1, 2**32 - 40), n=st.integers(1, 40))
@example(first=65535 - 39, n=40).via("the last frame at 65535: the header holds the range")
@example(first=65535 - 38, n=40).via("one past: the header cannot")
@example(first=100_000, n=40).via("issue 17.10: wrapped to 34464 before")
@example(first=2**32 - 40, n=40).via("the largest TRIAL fields hold")
def test_c3d_first_frame_round_trips_past_16_bits(tmp_path, first, n):
    """Any first frame TRIAL:ACTUAL_START_FIELD can hold is kept, the header's 16-bit words count the frames
    right, and ezc3d reads the same count and fields."""
    path = tmp_path / f"f{first}_{n}.c3d"
    xyz = np.arange(n * 3, dtype=float).reshape(n, 1, 3)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        write_c3d(path, ["A"], xyz, 100.0, first_frame=first)
        trial = read_trial(path)
    assert trial.frames.tolist() == list(range(first, first + n))
    head_first, head_last, start, end, ez_frames = _c3d_frame_words(path)
    assert head_last - head_first + 1 == n == ez_frames and 1 <= head_first and head_last <= 65535
    if first + n - 1 <= 65535:  # the header holds the range
        assert (head_first, start, end) == (first, None, None)
    else:
        assert (start, end) == (first, first + n - 1)


@pytest.mark.parametrize("first,n", [(0, 3), (-7, 3), (2**32 - 2, 3)])
def test_a_first_frame_c3d_cannot_hold_is_warned_and_numbered_from_1(tmp_path, first, n):
    path = tmp_path / "t.c3d"
    with pytest.warns(AnkleKinWarning) as caught:
        write_c3d(path, ["A"], np.ones((n, 1, 3)), 100.0, first_frame=first)
    assert [str(w.message) for w in caught] == [
        f"{path}: the trial's first frame {first} cannot be kept in a C3D file (its frame numbers run from 1 to "
        "4294967295); the file numbers the frames from 1: the csv or parquet tables keep the original numbers"]
    assert read_trial(path).frames.tolist() == [1, 2, 3]
    assert _c3d_frame_words(path) == (1, 3, None, None, 3)


def test_marker_lookup_exact_prefixed_and_close_matches(tmp_path):
    path = tmp_path / "p.c3d"
    write_c3d(path, ["Subj:RSK1", "RSK2", "RSK2b"], np.zeros((1, 3, 3)), 100.0)
    trial = read_trial(path)
    assert trial.marker_index("RSK1") == 0 and trial.marker_index("RSK2") == 1
    with pytest.raises(MarkerNotFoundError, match=r"marker 'RSK3' not found; did you mean 'RSK2'"):
        trial.marker_index("RSK3")


def test_files_that_are_not_trials(tmp_path):
    with pytest.raises(TrialReadError, match="trial file not found"):
        read_trial(tmp_path / "nope.c3d")
    with pytest.raises(TrialReadError, match="is a directory"):
        read_trial(tmp_path)
    junk = tmp_path / "junk.c3d"
    junk.write_bytes(b"\x00" * 2000)
    with pytest.raises(TrialReadError, match="not a C3D file"):
        read_trial(junk)
    bin_ = tmp_path / "x.bin"
    bin_.write_bytes(b"\x00\x01\x02")
    with pytest.raises(TrialReadError, match="not a C3D file or an NDI export"):
        read_trial(bin_)


@pytest.mark.parametrize("name", ["Eb015pi.c3d", "Eb015pr.c3d", "Eb015vi.c3d", "Eb015vr.c3d"])
def test_real_c3d_shank_foot_clusters(name):
    trial = read_trial(shared(f"c3dorg/sample_01/{name}"))
    assert trial.xyz.shape == (450, 26, 3) and trial.rate_hz == 50 and trial.frames[0] == 1
    foot = trial.markers(["RFT1", "RFT2", "RFT3"])
    assert np.isfinite(foot).all() and np.isnan(trial.xyz).any()  # gaps are elsewhere (README facts)


def test_real_c3d_sgi_mips_reads_like_the_intel_encoding():
    """ezc3d refuses SGI/MIPS (big-endian) files; the reader takes them, and gets the same numbers."""
    sgi = read_trial(shared("c3dorg/sample_01/Eb015si.c3d"))
    pc = read_trial(shared("c3dorg/sample_01/Eb015pi.c3d"))
    assert sgi.labels == pc.labels and sgi.rate_hz == pc.rate_hz
    np.testing.assert_array_equal(np.isnan(sgi.xyz), np.isnan(pc.xyz))
    np.testing.assert_allclose(sgi.xyz, pc.xyz, atol=1e-3)


def test_sgi_file_with_a_little_endian_record_offset_reads_as_the_intel_one():
    """sgi_real.c3d's last parameter record stores its next-record offset little-endian; tolerated, it reads
    identically to pc_real.c3d (the only big-endian float file here: the MIPS float path on real data)."""
    with pytest.warns(AnkleKinWarning, match="parameter LABELS stores its next-record offset in the other byte order"):
        sgi = read_trial(shared("c3dorg/sample_02/sgi_real.c3d"))
    pc = read_trial(shared("c3dorg/sample_02/pc_real.c3d"))
    assert sgi.labels == pc.labels and sgi.rate_hz == pc.rate_hz and sgi.n_frames == pc.n_frames
    np.testing.assert_array_equal(np.isnan(sgi.xyz), np.isnan(pc.xyz))
    np.testing.assert_allclose(sgi.xyz, pc.xyz, atol=1e-3)


@pytest.mark.parametrize("text,expected", [
    ("Frame,A x,A y,A z,\n\n1,1,2,3,\n2, MiSsInG ,null,NA,\n3,4,5,6,\n", [[1, 2, 3], [np.nan] * 3, [4, 5, 6]]),
    ("Frame,A x,A y,A z\r1,1,2,3\r2,4,5,6\r", [[1, 2, 3], [4, 5, 6]]),  # old-Mac line ends
])
def test_text_unusual_missing_words_blank_lines_and_cr(tmp_path, text, expected):
    header = HEADER.replace("\n", "\r") if "\r" in text else HEADER
    with warnings.catch_warnings():  # (a case with fewer rows than the header's 3 is also said to be truncated)
        warnings.filterwarnings("ignore", ".*truncated: 'Number of frames: 3' but the file holds 2", AnkleKinWarning)
        trial = read_trial(write(tmp_path, "odd.csv", header + text))
    np.testing.assert_array_equal(trial.xyz[:, 0], np.array(expected, dtype=float))


def test_text_header_oddities(tmp_path):
    with pytest.warns(AnkleKinWarning, match="Number of frames: 99999999999999' but the file holds 1 data rows"):
        huge = read_trial(write(tmp_path, "h.csv", "Number of frames: 99999999999999\nFrequency: 10\nUnits: mm\n\n"
                                "Frame,A x,A y,A z\n1,1,2,3\n"))
    assert huge.xyz.shape == (1, 1, 3)  # the header's frame count is a hint, never an allocation
    lead = read_trial(write(tmp_path, "l.csv", "  Frequency: 10\nUnits: mm\n\nFrame,A x,A y,A z\n1,1,2,3\n"))
    assert lead.labels == ["A"]  # a leading space is not an NDI binary header
    one = HEADER.replace("frames: 3", "frames: 1")
    dup = read_trial(write(tmp_path, "d.csv", one + "Frame,A x,A y,A z,A x,A y,A z\n1,1,2,3,4,5,6\n"))
    with pytest.raises(MarkerNotFoundError, match="ambiguous: 2 points"):
        dup.marker_index("A")


def _quirky(tmp_path, **quirks):
    from c3d_writer import write

    rng = np.random.default_rng(0)
    xyz = 1000.0 + np.cumsum(rng.normal(0, 1, (400, 3, 3)), axis=0)  # smooth trajectories
    write(tmp_path / "q.c3d", ["A", "B", "C"], xyz, 100.0, **quirks)
    return xyz


def test_a_data_start_off_by_a_block_is_corrected_from_the_layout(tmp_path):
    xyz = _quirky(tmp_path, data_start_shift=1, pad=True)
    with pytest.warns(AnkleKinWarning, match="POINT:DATA_START says block .* only the header's fits"):
        trial = read_trial(tmp_path / "q.c3d")
    np.testing.assert_allclose(trial.xyz, xyz, atol=1e-3)


def test_an_impossible_long_frames_count_and_the_padding(tmp_path):
    xyz = _quirky(tmp_path, long_frames=2**31, pad=True)
    with pytest.warns(AnkleKinWarning, match="truncated: .* 2147483648 frames but the file holds 400"):
        trial = read_trial(tmp_path / "q.c3d")
    assert trial.n_frames == 400  # the zeros padding the last block are not frames
    np.testing.assert_allclose(trial.xyz, xyz, atol=1e-3)


@pytest.mark.parametrize("scale", [0.0, float("nan")])
def test_a_zero_or_nan_point_scale_uses_the_headers(tmp_path, scale):
    xyz = _quirky(tmp_path, param_scale=scale)
    with pytest.warns(AnkleKinWarning, match="POINT:SCALE is .*; using the header's scale -1"):
        trial = read_trial(tmp_path / "q.c3d")
    np.testing.assert_allclose(trial.xyz, xyz, atol=1e-3)


def test_a_non_finite_point_rate_uses_the_headers(tmp_path):
    _quirky(tmp_path, param_rate=float("inf"))
    with pytest.warns(AnkleKinWarning, match="POINT:RATE is inf; using the header's rate 100 Hz"):
        trial = read_trial(tmp_path / "q.c3d")
    assert trial.rate_hz == 100.0 and trial.time_s[1] == pytest.approx(0.01)


def _walker(n_markers=11, frames=400, seed=1):
    """Smooth trajectories (F, M, 3) mm around a standing adult's marker cloud."""
    rng = np.random.default_rng(seed)
    base = rng.uniform([-200, -150, 50], [200, 150, 1700], (n_markers, 3))
    return base + np.cumsum(rng.normal(0, 0.5, (frames, n_markers, 3)), axis=0)


def test_point_used_disagreeing_with_the_header_takes_the_count_that_fills_the_data(tmp_path):
    """POINT:USED 12 beside a header's 11, where only 11 points per frame fill the data section: the header's
    count is read (the parameter's made every coordinate garbage), with a warning naming both."""
    from c3d_writer import write

    xyz = _walker(11)
    write(tmp_path / "u.c3d", [f"M{i}" for i in range(11)], xyz, 100.0, param_used=12, pad=True)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        trial = read_trial(tmp_path / "u.c3d")
    messages = [str(w.message) for w in caught if issubclass(w.category, AnkleKinWarning)]
    assert trial.labels == [f"M{i}" for i in range(11)] and trial.n_frames == 400
    np.testing.assert_allclose(trial.xyz, xyz, atol=1e-3)
    assert any("POINT:USED says 12 points, the header 11" in m for m in messages)
    assert not any("truncated" in m for m in messages)


@pytest.mark.parametrize("stored, used, pad", [(11, 12, True), (12, 11, True), (12, 11, False), (5, 7, True),
                                               (6, 4, False)])
@pytest.mark.parametrize("frames", [1, 20])
def test_a_short_trial_whose_point_counts_both_fill_the_data_reads_the_stored_points(tmp_path, stored, used, pad,
                                                                                      frames):
    """A short trial (a digitization of 1 or 20 frames): POINT:USED's and the header's counts both fill the
    data section's last block, so size alone cannot tell them apart; the larger count would read the last
    block's zero padding (the smaller is right) or real samples (the larger is right). The stored points are
    read either way, with a warning naming both counts (the parameter's count was read, silently garbage)."""
    from c3d_writer import write

    xyz = _walker(stored, frames)
    write(tmp_path / "u.c3d", [f"M{i}" for i in range(max(stored, used))], xyz, 100.0, param_used=used, pad=pad)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        trial = read_trial(tmp_path / "u.c3d")
    messages = [str(w.message) for w in caught if issubclass(w.category, AnkleKinWarning)]
    assert trial.xyz.shape == xyz.shape
    np.testing.assert_allclose(trial.xyz, xyz, atol=1e-3)
    assert any(f"POINT:USED says {used} points, the header {stored}" in m for m in messages), messages


@pytest.mark.parametrize("stored, header_scale, param_scale", [("int", 0.1, -1.0), ("int", 0.1, -0.1),
                                                               ("float", -1.0, 0.1)])
def test_point_scales_of_opposite_signs_take_the_storage_that_fills_the_data(tmp_path, stored, header_scale,
                                                                            param_scale):
    """The header's scale and POINT:SCALE disagree in sign, i.e. on integer or float samples: the storage whose
    frames fill the data section is read, with a warning naming both (the parameter's sign was taken: every
    coordinate garbage, up to 1e38, and only a 'truncated' warning)."""
    from c3d_writer import write

    xyz = _walker(5, 200)
    write(tmp_path / "s.c3d", [f"M{i}" for i in range(5)], xyz, 100.0, pad=True, param_scale=param_scale,
          int_scale=header_scale if stored == "int" else None)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        trial = read_trial(tmp_path / "s.c3d")
    messages = [str(w.message) for w in caught if issubclass(w.category, AnkleKinWarning)]
    assert trial.xyz.shape == xyz.shape
    np.testing.assert_allclose(trial.xyz, xyz, atol=0.051 if stored == "int" else 1e-3)
    assert any(f"POINT:SCALE is {param_scale:g}" in m and f"the header's {header_scale:g}" in m
               for m in messages), messages
    assert not any("truncated" in m for m in messages)


def test_disagreeing_integer_point_scales_default_to_the_headers(tmp_path):
    """Integer data stored with the header's scale 0.1 beside a POINT:SCALE of 0.04: the header's by default
    (BTK's rule), the parameter's with point_scale='parameter'; the warning gives both scales and the marker
    cloud's size under each."""
    from c3d_writer import write

    xyz = _walker(6, 200)
    write(tmp_path / "s.c3d", [f"M{i}" for i in range(6)], xyz, 100.0, int_scale=0.1, param_scale=0.04)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        header = read_trial(tmp_path / "s.c3d")
    with pytest.warns(AnkleKinWarning, match="using POINT:SCALE's .* set `point_scale: header`"):
        param = read_trial(tmp_path / "s.c3d", point_scale="parameter")
    np.testing.assert_allclose(header.xyz, xyz, atol=0.051)  # int16 steps of 0.1 mm
    np.testing.assert_allclose(param.xyz, header.xyz * 0.4, rtol=1e-6)
    size = np.median(np.max(xyz.max(axis=1) - xyz.min(axis=1), axis=-1))  # numpy written out, from the truths
    note = next(str(w.message) for w in caught if "disagree" in str(w.message))
    assert "the header's point scale (0.1) and POINT:SCALE's (0.04) disagree" in note
    spans = [float(v) for v in re.findall(r"spans (\d+) mm under it, (\d+) mm", note)[0]]
    assert spans == pytest.approx([size, 0.4 * size], abs=1.0)


def test_point_scale_is_a_session_key(tmp_path):
    from ankle_kin.config import Session
    from ankle_kin.errors import ConfigError

    base = {"rigid_bodies": {"A": ["a", "b", "c"], "B": ["d", "e", "f"]}, "reference": "A", "moving": "B",
            "virtual_points": {"P": [0, 0, 0], "Q": [0, 1, 0], "R": [1, 0, 0]}, "trials": ["t.c3d"],
            "neutral": "first"}
    assert Session.from_dict(base, tmp_path).point_scale == "header"
    assert Session.from_dict({**base, "point_scale": "parameter"}, tmp_path).point_scale == "parameter"
    with pytest.raises(ConfigError, match="point_scale.*expected one of header, parameter, got 'both'"):
        Session.from_dict({**base, "point_scale": "both"}, tmp_path)


@pytest.mark.parametrize("n_markers", [3, 8])  # padding of 256 bytes (5 frames' worth) / none at all
def test_a_header_first_frame_of_zero_reads_what_the_file_holds(tmp_path, n_markers):
    """Raw header frames 0..400 over 400 stored frames: 400 frames, as ezc3d reads them; the zeros padding the
    last block are not a frame with every marker at (0, 0, 0), and no 'truncated' warning either."""
    import ezc3d

    from c3d_writer import write

    xyz = _walker(n_markers)
    write(tmp_path / "z.c3d", [f"M{i}" for i in range(n_markers)], xyz, 100.0, header_frames=(0, 400), pad=True)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        trial = read_trial(tmp_path / "z.c3d")
    assert not [w for w in caught if issubclass(w.category, AnkleKinWarning)]
    points = ezc3d.c3d(str(tmp_path / "z.c3d"))["data"]["points"]
    assert trial.n_frames == points.shape[2] == 400
    np.testing.assert_allclose(trial.xyz, xyz, atol=1e-3)
    assert list(trial.frames[[0, -1]]) == [1, 400]


def test_a_header_first_frame_of_zero_counting_from_zero_keeps_its_last_frame(tmp_path):
    """Raw header frames 0..399 over 400 stored frames (a writer counting from 0): all 400 are read."""
    from c3d_writer import write

    xyz = _walker(3)
    write(tmp_path / "z.c3d", ["A", "B", "C"], xyz, 100.0, header_frames=(0, 399), pad=True)
    trial = read_trial(tmp_path / "z.c3d")
    np.testing.assert_allclose(trial.xyz, xyz, atol=1e-3)


from hypothesis import assume, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


@settings(max_examples=25, deadline=None)
@given(n_markers=st.integers(1, 12), frames=st.integers(1, 300), extra=st.integers(-2, 2), zero_first=st.booleans())
def test_layout_from_the_data_section_whatever_the_padding(n_markers, frames, extra, zero_first):
    """Any point count and frame count (so any padding of the last block), POINT:USED off by ``extra`` and the
    header's frames 0..F or 1..F: the stored trajectories and F frames, wherever POINT:USED's layout cannot
    fill the data section (where both fill it, nothing in the file tells them apart)."""
    import tempfile
    from pathlib import Path

    from c3d_writer import write

    used = max(n_markers + extra, 1)
    data = -(-frames * n_markers * 16 // 512) * 512  # float frames of 4 words per point, padded to a block
    counts = (frames + 1, frames) if zero_first else (frames,)
    assume(used == n_markers or not any(0 <= data - n * used * 16 < 512 for n in counts))

    xyz = _walker(n_markers, frames, seed=n_markers * 1000 + frames)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "p.c3d"
        write(path, [f"M{i}" for i in range(n_markers)], xyz, 100.0, pad=True,
              param_used=used, header_frames=(0, frames) if zero_first else None)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            trial = read_trial(path)
    np.testing.assert_allclose(trial.xyz, xyz, atol=1e-3)
    messages = [str(w.message) for w in caught if issubclass(w.category, AnkleKinWarning)]
    assert not any("truncated" in m for m in messages)
    assert any("POINT:USED says" in m for m in messages) == (used != n_markers)


def test_one_odd_missing_cell_stays_on_the_fast_path(tmp_path, monkeypatch):
    from ankle_kin.io import ndi_text
    from ankle_kin.io.ndi_text import format_ndi_text

    rng = np.random.default_rng(0)
    xyz = rng.normal(0, 300, (5000, 3, 3))
    text = format_ndi_text(["A", "B", "C"], xyz, 100.0).splitlines()
    header = next(i for i, line in enumerate(text) if line.startswith("Frame"))
    cells = text[header + 4000].split(",")
    cells[2] = " null "
    text[header + 4000] = ",".join(cells)
    (tmp_path / "t.csv").write_text("\n".join(text) + "\n")

    def slow(*args):
        raise AssertionError("the slow path was taken")

    monkeypatch.setattr(ndi_text, "_read_as_text", slow)
    trial = read_trial(tmp_path / "t.csv", units="mm")
    assert np.isnan(trial.xyz[3999, 0]).all() and np.isfinite(trial.xyz[np.arange(5000) != 3999]).all()
    monkeypatch.undo()
    cells[2] = "garbage"
    text[header + 4000] = ",".join(cells)
    (tmp_path / "t.csv").write_text("\n".join(text) + "\n")
    with pytest.raises(ak.AnkleKinError, match="malformed data rows"):
        read_trial(tmp_path / "t.csv", units="mm")


def test_out_of_memory_while_reading_says_so(specimen, monkeypatch):
    from ankle_kin.io.c3d_format import PointLayout

    def no_memory(*args, **kw):
        raise MemoryError()

    monkeypatch.setattr(PointLayout, "read", no_memory)
    with pytest.raises(ak.AnkleKinError, match=r"walk_01.c3d: not enough memory to read the trial \(MemoryError\)"):
        read_trial(specimen / "walk_01.c3d")


def test_more_than_65535_frames_are_all_read(tmp_path, cli):
    """Our files carry the count in TRIAL:ACTUAL_END_FIELD ; a plain ezc3d file has only its 16-bit
    counts, and the data section's size tells the rest."""
    import warnings

    import ezc3d

    rc, _, err = cli("simulate", "ankle", tmp_path / "s", "--frames", "70000", "--format", "c3d", "--noise-mm", "0")
    assert rc == 0, err
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        trial = read_trial(tmp_path / "s" / "walk_01.c3d")
    assert trial.n_frames == 70000 and trial.frames[-1] == 70000
    truth = pd.read_csv(tmp_path / "s" / "truth" / "walk_01.csv")
    assert len(truth) == trial.n_frames
    c = ezc3d.c3d()
    c["parameters"]["POINT"]["RATE"]["value"] = [100.0]
    c["parameters"]["POINT"]["LABELS"]["value"] = ["A"]
    c["parameters"]["POINT"]["UNITS"]["value"] = ["mm"]
    c["data"]["points"] = np.ones((4, 1, 70000))
    c.write(str(tmp_path / "plain.c3d"))
    with pytest.warns(ak.AnkleKinWarning, match="frame counts stop at 65535 .* the data section holds 70000 frames"):
        assert read_trial(tmp_path / "plain.c3d").frames[-1] == 70000


def test_inspect_point_scale_option(tmp_path, cli):
    import json

    from c3d_writer import write

    xyz = _walker(4, 50)
    write(tmp_path / "s.c3d", [f"M{i}" for i in range(4)], xyz, 100.0, int_scale=0.1, param_scale=0.05)
    means = {}
    for choice in ("header", "parameter"):
        rc, out, _ = cli("inspect", tmp_path / "s.c3d", "--json", "--point-scale", choice)
        info = json.loads(out)
        other = "parameter" if choice == "header" else "header"
        assert any(w.endswith(f"set `point_scale: {other}` in the session (inspect: --point-scale {other})")
                   for w in info["warnings"]), info["warnings"]  # inspect has no session: its option too
        assert rc == 0 and any(f"(point_scale: {choice})" in w for w in info["warnings"])
        means[choice] = np.array(info["markers"]["M0"]["mean_mm"])
    np.testing.assert_allclose(means["header"], xyz[:, 0].mean(axis=0), atol=0.06)
    np.testing.assert_allclose(means["parameter"], means["header"] / 2, atol=1e-3)
    rc, _, err = cli("inspect", tmp_path / "s.c3d", "--point-scale", "both")
    assert rc != 0 and "both" in err


def test_a_session_chooses_the_point_scale(specimen):
    """walk_01.c3d rewritten as integers with the header's scale 0.1 beside a POINT:SCALE of 0.2: by default
    every row is as with the float file; `point_scale: parameter` doubles the coordinates, so the clusters no
    longer match their reference geometry and no row is ok."""
    import ankle_kin as ak

    from c3d_writer import write
    from conftest import edit_session

    walk = read_trial(specimen / "walk_01.c3d")
    before = ak.process(specimen / "session.yaml").tables["walk_01"]
    write(specimen / "walk_01.c3d", walk.labels, walk.xyz, walk.rate_hz, int_scale=0.1, param_scale=0.2)
    with pytest.warns(AnkleKinWarning, match=r"walk_01.c3d: the header's point scale \(0.1\).*point_scale: header"):
        header = ak.process(specimen / "session.yaml").tables["walk_01"]
    assert list(header["status"]) == list(before["status"])
    np.testing.assert_allclose(header["alpha_deg"], before["alpha_deg"], atol=0.3, equal_nan=True)  # 0.1 mm steps
    with warnings.catch_warnings(record=True) as caught:  # (the fit residual warnings too)
        warnings.simplefilter("always")
        param = ak.process(edit_session(specimen, point_scale="parameter")).tables["walk_01"]
    assert any("using POINT:SCALE's (point_scale: parameter)" in str(w.message) for w in caught)
    assert (param["status"] != "ok").all()
