"""A specimen: its rigid bodies and one or more joints between them (a cadaveric foot may pin several bones:
tibia -> talus -> calcaneus -> metatarsals, one joint per pair, each with its own virtual frame)."""

from __future__ import annotations

from dataclasses import dataclass

from typing import Callable, Iterable

from ..table import Table
from ..trial import Trial
from .body import RigidBody
from .joint import Joint, JointRun, TrialAngles
from .neutral import TRIAL_CHUNK
from .pose import Pose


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
        results = self.run((trial.slice(s, s + TRIAL_CHUNK) for s in range(0, max(trial.n_frames, 1), TRIAL_CHUNK)),
                           lambda name, piece: pieces[name].append(piece), trial.source)
        for name, res in results.items():
            res.table = Table.concat(pieces[name])
        return results

    def run(self, chunks: Iterable[Trial], emit: Callable[[str, Table], None], source) -> dict[str, TrialAngles]:
        """Every joint over one trial given as consecutive chunks: each body is fitted once per chunk (two
        joints that share it share its fit); ``emit(joint name, rows)`` receives each joint's table rows in
        order as they are ready. Returns joint name -> :class:`TrialAngles` (without tables)."""
        runs = {name: JointRun(joint, source) for name, joint in self.joints.items()}
        for chunk in chunks:
            poses: dict[tuple[str, str], Pose] = {}
            for name, joint in self.joints.items():
                for body in (joint.reference, joint.moving):
                    key = (body.name, joint.fit)
                    if key not in poses:
                        poses[key] = body.fit(chunk.xyz[:, body.columns(chunk)], joint.fit)
                A, B = poses[joint.reference.name, joint.fit], poses[joint.moving.name, joint.fit]
                for piece in runs[name].add(chunk, A, B):
                    emit(name, piece)
        results = {}
        for name, run in runs.items():
            ready, results[name] = run.finish()
            for piece in ready:
                emit(name, piece)
        return results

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
