# The paper's DMP augmentation (section 4.1.1): copies keep their source's path shape.
# Lay it over config.yaml with --config, e.g.
#   python -m hrc_viz.data --config assets/paper_copies.yaml generate --out data_paper --seed 0
# The default (augment.shape_mix 1.0) also blends in another person's path shape (README, Mixing path shapes).
augment:
  shape_mix: 0.0
