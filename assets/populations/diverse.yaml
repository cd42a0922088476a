# A synthetic population whose people differ far more from one another than the shipped one's:
# lay it over config.yaml with --config, e.g.
#   python -m hrc_viz.data --config assets/populations/diverse.yaml generate --out data_diverse
# Widened until a person left out of training costs about what a new real person costs (README,
# "A harder synthetic population").  Within-person jitters are the shipped ones.
synthetic:
  subject_duration: [0.8, 2.4]     # s (shipped: [1.0, 1.9])
  duration_limits: [0.6, 3.5]      # s (shipped: [0.8, 2.5])
  subject_lift: [0.04, 0.28]       # m (shipped: [0.08, 0.20])
  subject_bow: [-0.08, 0.08]       # m (shipped: [-0.04, 0.04])
  subject_swerve: 0.05             # m (shipped: 0, none)
  subject_divergence: [0.0, 0.45]  # 1 (shipped: [0.0, 0.15])
  subject_start_offset: 0.06       # m (shipped: 0.02; with start_jitter still inside the start area)
  subject_end_offset: 0.025        # m (shipped: 0, none)
  subject_pause: [0.0, 0.5]        # s (shipped: [0, 0], none)
