# ankle-kin session with several joints: a cadaveric foot with pinned bones (tibia -> talus -> calcaneus),
# one joint per pair, each with its own virtual frame digitized on its reference bone.
# Tables go to OUT/<joint>/<trial>.csv; summary.csv gets a `joint` column.
# A template: its trials are not in the repository. Relative paths resolve against this file's folder, so it
# needs, beside it (with the markers named below):
# Needs: digitize_lat_mall.c3d, digitize_med_mall.c3d, digitize_tibia.c3d, digitize_talus_lat.c3d, digitize_talus_med.c3d, digitize_talus_sup.c3d, static.c3d, pivot.c3d, loading_01.c3d, loading_02.c3d
# Copy it beside your trials, edit it, then run:  ankle-kin process session.yaml
specimen: FOOT07
units: mm
rate_hz: 100

rigid_bodies:
  tibia: [TB1, TB2, TB3, TB4]
  talus: [TA1, TA2, TA3]
  calcaneus: [CA1, CA2, CA3]
  probe: [PR1, PR2, PR3]

# the tip from a pivot calibration trial of the same probe (`ankle-kin pivot pivot.c3d --markers PR1,PR2,PR3`)
probe: {body: probe, tip_from: pivot.c3d}

neutral: {trial: static.c3d}   # every joint's, unless the joint gives its own
decomposition: jcs             # every joint's, unless the joint gives its own
side: left                     # a left foot: reported with the same clinical signs as a right one

joints:
  talocrural:
    reference: tibia
    moving: talus
    virtual_points: {P: digitize_lat_mall.c3d, Q: digitize_med_mall.c3d, R: digitize_tibia.c3d}
    names: {x: dorsiflexion, y: internal_rotation, z: -inversion}   # ISB's signs (with jcs, either side)
  subtalar:
    reference: talus
    moving: calcaneus
    virtual_points: {P: digitize_talus_lat.c3d, Q: digitize_talus_med.c3d, R: digitize_talus_sup.c3d}
    decomposition: xyz         # about the talus' fixed virtual axes

trials: [loading_01.c3d, loading_02.c3d]
output: out/FOOT07
