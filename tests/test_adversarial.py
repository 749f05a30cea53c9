"""Issue 12: bad input of every kind gives one clear line, no traceback, no input changed, nothing wrong
marked ok. Each test here failed on the code before the fix it guards."""

import os

import numpy as np
import pandas as pd
import pytest

import ankle_kin as ak
from ankle_kin.io import read_trial
from ankle_kin.io.c3d import write_c3d

from conftest import edit_session


def one_error(err: str) -> str:
    lines = [line for line in err.splitlines() if line.startswith("Error:")]
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


def test_a_stuck_cluster_is_not_ok(specimen, tmp_path, cli):
    """All four shank markers at one point (a stuck export): no angles, a status saying why (was theta 158 'ok')."""
    trial = read_trial(specimen / "walk_01.c3d")
    xyz = trial.xyz.copy()
    cols = [trial.labels.index(m) for m in ("SH1", "SH2", "SH3", "SH4")]
    xyz[100:120, cols] = xyz[100:120, cols[:1]]
    write_c3d(specimen / "walk_01.c3d", trial.labels, xyz, trial.rate_hz)
    rc, _, err = cli("process", specimen / "session.yaml", "--out", tmp_path / "o")
    assert rc == 0, err
    table = pd.read_csv(tmp_path / "o" / "walk_01.csv")
    stuck = table.iloc[100:120]
    assert stuck["theta_deg"].isna().all()
    misfit = "reference: fit residual above 5 mm (markers do not match the body's geometry)"
    assert stuck["status"].str.startswith(misfit).all()  # (some frames also have a foot marker missing)
    assert not table.drop(index=range(100, 120))["status"].str.startswith(misfit).any()
    rc, _, _ = cli("process", edit_session(specimen, max_residual_mm=1000.0), "--out", tmp_path / "loose")
    assert rc == 0 and not pd.read_csv(tmp_path / "loose" / "walk_01.csv")["status"].str.contains("residual").any()


@pytest.mark.parametrize("changes,where", [
    ({"virtual_points": {"P": [40, 0, 0], "Q": [-40, 0, 0], "R": [float("inf"), 0, 0]}}, "virtual_points.R[0]"),
    ({"probe": {"body": "probe", "tip": [27.7, float("nan"), 7.9]}}, "probe.tip[1]"),
    ({"rate_hz": 10**400}, "rate_hz"),
    ({"trials": [{"file": "walk_01.c3d", "nominal_deg": 10**400}]}, "trials[0].nominal_deg"),
])
def test_non_finite_numbers_are_errors(specimen, cli, changes, where):
    path = edit_session(specimen, **changes)
    rc, _, err = cli("process", path)
    assert rc == 1
    assert one_error(err).startswith(f"Error: {path}: at key {where}: ")
    assert "not a finite number" in err


def yaml_error(tmp_path, cli, text):
    path = tmp_path / "s.yaml"
    path.write_text(text)
    rc, _, err = cli("process", path)
    assert rc == 1
    return one_error(err)


def test_yaml_bombs_deep_nesting_and_big_files_are_refused(tmp_path, cli):
    bomb = "a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"{c}: &{c} [*{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}]\n" for p, c in zip("abcdefgh", "bcdefghi"))
    assert "expands to more than 100000 values" in yaml_error(tmp_path, cli, bomb + "specimen: *i\n")
    assert "nested deeper than 64 levels" in yaml_error(tmp_path, cli, "specimen: " + "[" * 2000 + "]" * 2000 + "\n")
    assert "a session is at most 1048576 bytes" in yaml_error(tmp_path, cli, "trials: [" + "a.c3d, " * 200000 + "]\n")


def test_duplicate_keys_name_both_lines(tmp_path, cli):
    line = yaml_error(tmp_path, cli, "specimen: S\ntrials: [a.c3d]\nfit: svd\ntrials: [b.c3d]\n")
    assert line == f"Error: {tmp_path / 's.yaml'}: key 'trials' appears twice (lines 2 and 4); keep one"


@pytest.mark.parametrize("changes,expected", [
    ({"specimen": "../../../x"}, "at key specimen: '../../../x' becomes part of an output path"),
    ({"trials": ["walk_01.c3d", "uncertainty.csv"]}, "a trial named 'uncertainty' would collide"),
])
def test_names_that_would_become_bad_paths(specimen, cli, changes, expected):
    rc, _, err = cli("process", edit_session(specimen, **changes))
    assert rc == 1 and expected in one_error(err)


def test_a_pipe_is_not_called_a_directory(specimen, cli):
    os.mkfifo(specimen / "pipe.c3d")
    rc, _, err = cli("process", edit_session(specimen, trials=["pipe.c3d"]))
    assert rc == 1 and "pipe.c3d: is not a regular file (a pipe, socket or device)" in one_error(err)


def test_points_too_far_apart_are_not_said_to_coincide(specimen, cli):
    path = edit_session(specimen, virtual_points={"P": [1e300, 0, 0], "Q": [-1e300, 0, 0], "R": [0, 1, 0]})
    rc, _, err = cli("process", path)
    assert rc == 1 and "coincide" not in one_error(err) and "too far apart" in err


def test_uncertainty_and_batch_options_are_checked(specimen, tmp_path, cli):
    rc, _, err = cli("uncertainty", specimen / "session.yaml", "--noise-mm", "nan")
    assert rc == 1 and "--noise-mm and --tip-error-mm must be finite numbers, 0 or more" in one_error(err)
    rc, _, err = cli("uncertainty", specimen / "session.yaml", "--draws", "10000000")
    assert rc == 2  # beyond the option's range: usage error
    rc, out, err = cli("batch", specimen / "session.yaml", "--jobs", "99999999999", "--out-root", tmp_path / "b")
    assert rc == 0, err
    assert "with 1 workers" in out  # never more workers than specimens


def test_nan_rate_in_a_file_falls_back_to_the_session_rate(specimen):
    trial = read_trial(specimen / "walk_01.c3d")
    write_c3d(specimen / "walk_01.c3d", trial.labels, trial.xyz, float("nan"))
    table = ak.process(specimen / "session.yaml").tables["walk_01"]
    assert table["time_s"].iloc[1] == pytest.approx(0.01)  # the session's rate_hz: 100
    write_c3d(specimen / "walk_01.c3d", trial.labels, trial.xyz, float("inf"))
    with pytest.raises(ak.AnkleKinError, match="walk_01.c3d"):
        ak.process(edit_session(specimen, rate_hz=None))
