"""``python -m hrc_viz.supervisor benchmark ...``: the collaboration benchmark's CLI (``hrc_viz.collaboration``)."""

from hrc_viz.collaboration import main

if __name__ == "__main__":
    raise SystemExit(main())
