# What the shipped models (lstm.pt, pf.pt, transformer.pt) were trained with, laid over
# today's config.yaml: python -m hrc_viz.data --config models/shipped.yaml generate ... and
# python -m hrc_viz.intent --config models/shipped.yaml train ... (models/README.md).
# The defaults moved on after they were trained; each checkpoint carries its own inputs and
# sizes, so they run as they are (tests/test_intent.py checks they match this file).
augment:
  shape_mix: 0.0        # the paper's copies: each keeps its source's path shape (split 1: 890 / 300 / 235)
intent:
  normalisation: world  # standardised world xyz (the end-point prior needs velocity inputs: off)
