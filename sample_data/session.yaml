# Simulated ankle (ankle-kin simulate ankle): seed 0, noise 0.0 mm, tip error 0.0 mm, talocrural axis 4.0 deg from PQ.
# Ground truth: truth/<trial>.csv (from the construction).
specimen: SIM_ANKLE
units: mm
rate_hz: 100.0
rigid_bodies:
  shank:
  - SH1
  - SH2
  - SH3
  - SH4
  foot:
  - FT1
  - FT2
  - FT3
  probe:
  - PR1
  - PR2
  - PR3
probe:
  body: probe
  tip:
  - 27.7
  - 136.1
  - 7.9
reference: shank
moving: foot
virtual_points:
  P: digitize_P.c3d
  Q: digitize_Q.c3d
  R: digitize_R.c3d
neutral:
  trial: static.c3d
trials:
- walk_01.c3d
- walk_02.csv
output: out
