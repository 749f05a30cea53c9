"""The report: report.md and report.html built from the data (tables parsed back with html.parser), the
angles under the names the per-frame tables use, figures whose labels do not overlap, and outputs shared
with `uncertainty` in one folder."""

from __future__ import annotations

from html.parser import HTMLParser

import numpy as np
import pandas as pd
import pytest

from ankle_kin.simulate import write_goniometer

from conftest import edit_session


class Tables(HTMLParser):
    """Every <table> of a page as a list of rows, each a list of (tag, text) cells."""

    def __init__(self):
        super().__init__()
        self.tables: list[list[list[tuple[str, str]]]] = []
        self._cell: list[str] | None = None

    def handle_starttag(self, tag, attrs):
        if tag == "table":
            self.tables.append([])
        elif tag == "tr":
            self.tables[-1].append([])
        elif tag in ("td", "th"):
            self._cell = [tag, ""]

    def handle_data(self, data):
        if self._cell is not None:
            self._cell[1] += data

    def handle_endtag(self, tag):
        if tag in ("td", "th"):
            assert self._cell is not None, f"</{tag}> without its start tag"
            self.tables[-1][-1].append((self._cell[0], self._cell[1]))
            self._cell = None


def html_tables(path) -> list[list[list[tuple[str, str]]]]:
    parser = Tables()
    parser.feed(path.read_text())
    return parser.tables


@pytest.fixture
def goniometer(tmp_path):
    return write_goniometer(tmp_path / "g", seed=0, frames=20, misalign_deg=5.0)


def test_html_tables_hold_the_summary_under_the_names_of_the_per_frame_tables(goniometer, cli):
    """report.html parsed back: one row per trial with the summary's values (before: each table was one line
    of `|` text, shown as a header row of `---` cells), the angles under the per-frame tables' names."""
    session = edit_session(goniometer["session"].parent, names={"x": "flexion", "z": "abduction"})
    assert cli("report", session, "-q")[0] == 0
    out = session.parent / "out"
    table = pd.read_csv(out / "angle_p30.csv")
    named = [c for c in table.columns if c in ("flexion_deg", "abduction_deg")]
    assert named == ["flexion_deg", "abduction_deg"]
    summary = pd.read_csv(out / "summary.csv")
    trials, static = html_tables(out / "report.html")
    header = [text for _, text in trials[0]]
    assert {tag for tag, _ in trials[0]} == {"th"}
    assert header == ["trial", "frames", "valid_frac", "flexion_deg", "beta_deg", "abduction_deg", "theta_deg",
                      "theta_sd_deg"]
    assert len(trials) == 1 + len(summary)
    for row, (_, want) in zip(trials[1:], summary.iterrows()):
        cells = dict(zip(header, (text for _, text in row)))
        assert {tag for tag, _ in row} == {"td"} and len(row) == len(header)
        assert cells["trial"] == want["trial"] and int(cells["frames"]) == want["frames"]
        assert float(cells["flexion_deg"]) == pytest.approx(want["alpha_deg"], abs=5e-4)  # as the tables: x's angle
        assert float(cells["beta_deg"]) == pytest.approx(want["beta_deg"], abs=5e-4)
        assert float(cells["abduction_deg"]) == pytest.approx(want["gamma_deg"], abs=5e-4)
        assert float(cells["theta_deg"]) == pytest.approx(want["theta_deg"], abs=5e-4)
    static_header = [text for _, text in static[0]]
    assert static_header == ["trial", "nominal_deg", "theta_deg", "theta_error_deg", "flexion_deg", "beta_deg",
                             "abduction_deg"]
    assert len(static) == 1 + summary["nominal_deg"].notna().sum()
    assert not any("---" in text for t in (trials, static) for row in t for _, text in row)
    page = (out / "report.md").read_text()
    assert "| trial | frames | valid_frac | flexion_deg | beta_deg | abduction_deg |" in page
    assert "| trial | nominal_deg | theta_deg | theta_error_deg | flexion_deg | beta_deg | abduction_deg |" in page


def listing(folder):
    return sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file())


def test_report_and_uncertainty_keep_each_others_outputs(tmp_path, cli):
    """One folder (the default) for both: each command replaces only what it writes itself."""
    import json

    import yaml

    from ankle_kin.simulate import write_ankle_specimen

    write_ankle_specimen(tmp_path / "s", seed=1, frames=60)
    session = tmp_path / "s" / "session.yaml"
    out = tmp_path / "s" / "out"
    assert cli("report", session, "-q")[0] == 0
    report_files = [n for n in listing(out) if n.startswith("report")]
    assert report_files == ["report.html", "report.md", "report/walk_01.png", "report/walk_02.png"]
    page = (out / "report.md").read_text()
    rc, _, err = cli("uncertainty", session, "--draws", "5")
    assert rc == 0, err
    files = listing(out)
    assert set(report_files) <= set(files) and "uncertainty.csv" in files  # before: only uncertainty.csv was left
    assert (out / "report.md").read_text() == page
    assert set(pd.read_csv(out / "uncertainty.csv")["trial"]) == set(pd.read_csv(out / "summary.csv")["trial"])
    record = json.loads((out / "run.json").read_text())
    assert sorted(record["outputs"]) == files  # a later run knows every file is a run's
    unc = (out / "uncertainty.csv").read_text()
    assert cli("report", session, "-q")[0] == 0  # and the other way round
    assert listing(out) == files and (out / "uncertainty.csv").read_text() == unc
    edit_session(session.parent, trials=yaml.safe_load(session.read_text())["trials"][:1])
    assert cli("report", session, "-q")[0] == 0  # a command's own files no longer written are removed
    now = listing(out)
    assert "report/walk_01.png" in now and "report/walk_02.png" not in now and "walk_02.csv" not in now
    assert "uncertainty.csv" in now
    assert cli("process", session, "-q")[0] == 0  # process writes neither: both stay
    assert {"report.md", "report.html", "uncertainty.csv"} <= set(listing(out))


@pytest.mark.parametrize("names", [{}, {"x": "plantarflexion_dorsiflexion", "y": "internal_external_rotation",
                                        "z": "inversion_eversion_of_the_subtalar_joint"}])
def test_y_labels_of_the_angle_panels_do_not_overlap(names):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ankle_kin.model.joint import Joint
    from ankle_kin.report import _trial_axes, angle_labels

    joint = Joint.__new__(Joint)  # only its decomposition and names are needed for the labels
    joint.decomposition, joint.names = "xyz", names
    labels = angle_labels(joint)
    t = np.arange(50) / 100.0
    df = pd.DataFrame({"time_s": t, **{col: np.sin(t * (i + 1)) * 40 for i, (col, _) in enumerate(labels)}})
    fig = _trial_axes(plt, df, "S: walk (xyz, right)", labels)
    renderer = fig.canvas.get_renderer()
    boxes = [ax.yaxis.label.get_window_extent(renderer) for ax in fig.axes]
    whole = fig.bbox
    plt.close(fig)
    for i, a in enumerate(boxes):
        assert whole.x0 <= a.x0 and a.x1 <= whole.x1 and whole.y0 <= a.y0 and a.y1 <= whole.y1
        for b in boxes[i + 1:]:
            assert a.y1 <= b.y0 or b.y1 <= a.y0, f"y-labels overlap: {a} and {b}"


def test_joints_with_other_columns_get_a_summary_table_each(tmp_path, cli):
    """ankle with names, mtp in an Euler sequence without: each joint's table has its own angle columns."""
    import yaml
    from scipy.spatial.transform import Rotation

    from chain import build

    F = 40
    ramp = np.sin(np.linspace(0, np.pi / 2, F))[:, None]
    motions = {j: (Rotation.from_euler("xyz", ramp * [10.0, 5.0, 3.0], degrees=True), np.zeros((F, 3)))
               for j in ("ankle", "mtp")}
    session = build(tmp_path / "S", motions, frames=F)
    data = yaml.safe_load(session.read_text())
    data["joints"]["ankle"]["names"] = {"x": "dorsiflexion"}
    data["joints"]["mtp"]["decomposition"] = "zxz"  # an Euler sequence: angle1..3
    session.write_text(yaml.safe_dump(data, sort_keys=False))
    rc, _, err = cli("report", session, "-q")
    assert rc == 0, err
    out = session.parent / "out"
    summary = pd.read_csv(out / "summary.csv").set_index("joint")
    tables = html_tables(out / "report.html")
    ankle, mtp = [[text for _, text in t[0]] for t in tables[:2]]
    assert ankle == ["joint", "trial", "frames", "valid_frac", "dorsiflexion_deg", "beta_deg", "gamma_deg",
                     "theta_deg", "theta_sd_deg"]
    assert mtp[:4] == ankle[:4] and mtp[4:7] == ["angle1_deg", "angle2_deg", "angle3_deg"]
    for table, joint, col, source in ((tables[0], "ankle", "dorsiflexion_deg", "alpha_deg"),
                                      (tables[1], "mtp", "angle1_deg", "angle1_deg")):
        cells = dict(zip([text for _, text in table[0]], (text for _, text in table[1])))
        assert len(table) == 2 and cells["joint"] == joint
        assert float(cells[col]) == pytest.approx(summary.loc[joint, source], abs=5e-4)
    page = (out / "report.md").read_text()
    assert "### ankle" in page and "### mtp" in page


def test_markdown_tables_escape_a_pipe_in_a_cell():
    """A trial file named `w|1.c3d` (legal on POSIX): its row of report.md keeps as many cells as the header
    (an unescaped | split it into one more)."""
    import re

    from ankle_kin.report import PageTable

    lines = PageTable(["trial", "frames"], [["w|1", "400"], ["walk", "3"]]).markdown().splitlines()
    cells = [re.split(r"(?<!\\)\|", line.strip())[1:-1] for line in lines]
    assert [len(c) for c in cells] == [2, 2, 2, 2]
    assert cells[2][0].strip() == r"w\|1"
