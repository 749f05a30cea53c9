"""A specimen: its rigid bodies and one or more joints between them (a cadaveric foot may pin several bones:
tibia -> talus -> calcaneus -> metatarsals, one joint per pair, each with its own virtual frame)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Iterable

from ..table import Table
from ..trial import Trial
from .body import RigidBody
from .joint import Joint, TrialAngles, run_trial


@dataclass
class Specimen:
    """Bodies and joints; :meth:`angles` computes every joint of a trial.

    Attributes
    ----------
    joints : dict of str to Joint
    probe : RigidBody or None
        The digitizing probe (for the record).
    probe_tip : dict or None
        How the probe tip was obtained (``tip_mm``; from a pivot calibration also ``rms_mm``, ``sweep_deg``).

    Examples
    --------
    >>> result = ak.process("sample_data/session.yaml")
    >>> specimen = result.specimen                         # the session's joints
    >>> list(specimen.joints), list(specimen.bodies)
    (['joint'], ['shank', 'foot', 'probe'])
    >>> sorted(specimen.angles(ak.read_trial("sample_data/walk_02.csv")))
    ['joint']
    """

    joints: dict[str, Joint]
    probe: RigidBody | None = None
    probe_tip: dict | None = None

    @property
    def bodies(self) -> dict[str, RigidBody]:
        """Every body of the joints (and the probe), by name, in order of first use."""
        out: dict[str, RigidBody] = {}
        for j in self.joints.values():
            out.setdefault(j.reference.name, j.reference)
            out.setdefault(j.moving.name, j.moving)
        if self.probe is not None:
            out.setdefault(self.probe.name, self.probe)
        return out

    def angles(self, trial: Trial) -> dict[str, TrialAngles]:
        """Joint name -> its :class:`~ankle_kin.model.joint.TrialAngles` for ``trial``."""
        pieces: dict[str, list[Table]] = {name: [] for name in self.joints}
        results = self.run(trial.chunks, lambda name, piece: pieces[name].append(piece), trial.source)
        for name, res in results.items():
            res.table = Table.concat(pieces[name])
        return results

    def run(self, chunks: Callable[[], Iterable[Trial]], emit: Callable[[str, Table], None], source) -> dict[str, TrialAngles]:
        """Every joint over one trial given as consecutive chunks, in flat memory (see
        :func:`~ankle_kin.model.joint.run_trial`); ``emit(joint name, rows)`` receives each joint's table rows
        in order. Returns joint name -> :class:`TrialAngles` (without tables)."""
        return run_trial(self.joints, chunks, emit, source)

    def summary(self, results: dict[tuple[str, str], TrialAngles], nominal_deg: dict[str, float] | None = None,
                with_joint: bool = False) -> Table:
        """One row per (joint, trial) of ``results`` (see :meth:`Joint.summary_row`); ``with_joint`` adds a
        ``joint`` column first."""
        rows = []
        for (joint, trial), res in results.items():
            head = ({"joint": joint} if with_joint else {}) | {"trial": trial}
            nominal = {"nominal_deg": nominal_deg.get(trial, float("nan"))} if nominal_deg else None
            rows.append(head | self.joints[joint].summary_row(res, nominal))
        names = list(dict.fromkeys(k for r in rows for k in r))  # joints with other sequences add columns
        return Table.from_rows([{k: r.get(k, float("nan")) for k in names} for r in rows], names)
