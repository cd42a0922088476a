# A proxy of a small real set of another shape: 12 targets, two people, each working in a place of
# their own (their whole reach, start and targets, moved by up to 4 cm in x and y); lay it over
# config.yaml with --config, e.g.
#   python -m hrc_viz.data --config assets/populations/twelve_two_people.yaml generate --out data/twelve
# README, "Where a person works".  The people differ as much as the diverse population's, except
# that neither has an end offset of their own (a person's targets move with them, or not at all).
workcell:
  goal_area:                       # m, over all twelve targets
    center: [0.165, 0.195, 0.05]
    size: [0.32, 0.32, 0.10]
  slots:                           # m, a 3 x 4 grid: the shipped row of four and a row 5 cm either side
    - {name: s01, position: [0.0546, 0.2246, 0.03]}
    - {name: s02, position: [0.1046, 0.1746, 0.03]}
    - {name: s03, position: [0.1546, 0.1246, 0.03]}
    - {name: s04, position: [0.2046, 0.0746, 0.03]}
    - {name: s05, position: [0.090, 0.270, 0.03]}
    - {name: s06, position: [0.140, 0.220, 0.03]}
    - {name: s07, position: [0.190, 0.170, 0.03]}
    - {name: s08, position: [0.240, 0.120, 0.03]}
    - {name: s09, position: [0.1254, 0.3154, 0.03]}
    - {name: s10, position: [0.1754, 0.2654, 0.03]}
    - {name: s11, position: [0.2254, 0.2154, 0.03]}
    - {name: s12, position: [0.2754, 0.1654, 0.03]}
synthetic:
  n_recordings: 1080               # 540 of each person
  n_subjects: 2
  subject_duration: [0.8, 2.4]     # s (the diverse population's, as below)
  duration_limits: [0.6, 3.5]      # s
  subject_lift: [0.04, 0.28]       # m
  subject_bow: [-0.08, 0.08]       # m
  subject_swerve: 0.05             # m
  subject_divergence: [0.0, 0.45]  # 1
  subject_pause: [0.0, 0.5]        # s
  subject_workplace: 0.04          # m (0: both people in the same place)
augment:                           # generate's own splits need more than 890 (unused here)
  train: 2000
