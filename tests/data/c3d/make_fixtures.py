"""Writes the C3D files of this folder with py-c3d (``pip install c3d==0.6.0``, its own
writer, not this project's reader), so that the reader is tested on files it did not write.

    python tests/data/c3d/make_fixtures.py

Not run by the tests (the project does not depend on py-c3d); the files it wrote are kept.
The points are those of ``expected_points`` in ``tests/test_c3d.py``: 40 frames at 100 Hz, in
mm, of three markers; the hand's marker (``P03:RFIN``) goes from (100, 200, 300) to
(490, 200, 300) mm and is not seen in frames 0-2 and 20.
"""

from pathlib import Path

import c3d
import numpy as np

HERE = Path(__file__).parent
LABELS = ["P03:RFIN", "P03:RWRA", "P03:LFIN"]
FRAMES = 40
UNSEEN = (0, 1, 2, 20)


def points(k: int) -> np.ndarray:
    rfin = [100.0 + 10.0 * k, 200.0, 300.0]
    rwra = [100.0 + 10.0 * k, 150.0, 300.0 - 2.0 * k]
    lfin = [-100.0, 200.0, 250.0]
    out = np.zeros((3, 5), np.float32)
    out[:, :3] = [rfin, rwra, lfin]
    out[:, 3] = 1.0  # residual (mm)
    out[:, 4] = 3  # camera mask
    if k in UNSEEN:
        out[0, 3] = -1.0
    return out


for name, scale in (("reach_float.c3d", -1.0), ("reach_int.c3d", 0.1)):
    writer = c3d.Writer(point_rate=100.0, point_scale=scale, point_units="mm  ")
    writer.set_point_labels(LABELS)
    writer.add_frames([(points(k), np.zeros((0, 0))) for k in range(FRAMES)])
    with open(HERE / name, "wb") as fh:
        writer.write(fh)
    print(name, (HERE / name).stat().st_size, "bytes")
