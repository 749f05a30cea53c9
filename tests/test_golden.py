"""Golden regression on sample_data: the tables change only through `make golden`."""

from pathlib import Path

import pandas as pd

from ankle_kin.compare import compare_dirs, compare_tables
from ankle_kin.pipeline import process

ROOT = Path(__file__).resolve().parents[1]


def test_sample_data_matches_the_golden_tables(tmp_path):
    process(ROOT / "sample_data" / "session.yaml").write(tmp_path)
    diffs = compare_dirs(ROOT / "tests" / "golden", tmp_path, atol_deg=1e-6)
    assert [d.trial for d in diffs] == ["summary", "walk_01", "walk_02"]
    assert all(d.ok for d in diffs), [d.problems for d in diffs]


def test_sample_data_matches_its_ground_truth(tmp_path):
    process(ROOT / "sample_data" / "session.yaml").write(tmp_path)
    for stem in ("walk_01", "walk_02"):
        got = pd.read_csv(tmp_path / f"{stem}.csv")
        true = pd.read_csv(ROOT / "sample_data" / "truth" / f"{stem}.csv")
        ok = got["theta_deg"].notna()
        d = compare_tables(true[ok].reset_index(drop=True), got.loc[ok, true.columns].reset_index(drop=True), stem,
                           atol_deg=0.002)
        assert d.ok, d.problems


def test_the_comparison_can_fail(tmp_path):
    golden = pd.read_csv(ROOT / "tests" / "golden" / "walk_01.csv")
    changed = golden.copy()
    changed.loc[10, "alpha_deg"] += 1e-4
    changed = changed.drop(columns=["axis_z"])
    d = compare_tables(golden, changed, "walk_01")
    assert not d.ok
    assert d.problems == ["missing columns: axis_z", "alpha_deg: 1 rows beyond 1e-06 (max error 0.0001)"]


def test_sample_data_is_what_the_generator_writes(tmp_path):
    """sample_data/ holds only what the project generates (scripts/make_sample_data.py)."""
    from ankle_kin.simulate import write_ankle_specimen

    write_ankle_specimen(tmp_path, seed=0, noise_mm=0.0)
    committed = ROOT / "sample_data"
    for path in sorted(tmp_path.rglob("*")):
        if path.is_file():
            rel = path.relative_to(tmp_path)
            assert (committed / rel).read_bytes() == path.read_bytes(), \
                f"sample_data/{rel} is stale: run make sample-data"
