# A proxy of a small real set whose reaches go straight for their target: 12 targets 12.5 cm
# apart (the 12-target grid of twelve_two_people.yaml spread 2.5 times wider), two people,
# each in a place of their own (up to 4 cm in x and y), who head for the target from the start
# of the motion, with little sideways bow, no swerve and no hesitation.  On twelve_two_people.yaml
# every rule and network is near chance before 60 % of the motion; here the direction the hand
# has come carries the target from about 30 % on.  Lay it over config.yaml with --config:
#   python -m hrc_viz.data --config assets/populations/twelve_straight.yaml generate --out data/straight
# README, "Heading".
workcell:
  goal_area:                       # m, over all twelve targets
    center: [0.165, 0.195, 0.05]
    size: [0.75, 0.75, 0.10]
  slots:                           # m, a 3 x 4 grid, 12.5 cm apart
    - {name: s01, position: [-0.111, 0.269, 0.03]}
    - {name: s02, position: [0.014, 0.144, 0.03]}
    - {name: s03, position: [0.139, 0.019, 0.03]}
    - {name: s04, position: [0.264, -0.106, 0.03]}
    - {name: s05, position: [-0.0225, 0.3825, 0.03]}
    - {name: s06, position: [0.1025, 0.2575, 0.03]}
    - {name: s07, position: [0.2275, 0.1325, 0.03]}
    - {name: s08, position: [0.3525, 0.0075, 0.03]}
    - {name: s09, position: [0.066, 0.496, 0.03]}
    - {name: s10, position: [0.191, 0.371, 0.03]}
    - {name: s11, position: [0.316, 0.246, 0.03]}
    - {name: s12, position: [0.441, 0.121, 0.03]}
synthetic:
  n_recordings: 1080               # 540 of each person
  n_subjects: 2
  subject_duration: [0.8, 2.4]     # s
  duration_limits: [0.6, 3.5]      # s
  subject_lift: [0.04, 0.12]       # m
  subject_bow: [-0.02, 0.02]       # m
  subject_swerve: 0.0              # m
  subject_divergence: [0.0, 0.05]  # 1: aim at the target almost from the start ...
  divergence_span: 0.05            # 1: ... and turn to it at once
  subject_pause: [0.0, 0.0]        # s
  subject_workplace: 0.04          # m
augment:                           # generate's own splits need more than 890 (unused here)
  train: 2000
