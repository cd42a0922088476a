"""Zhang's camera calibration through OpenCV; the last board pose is the world frame (section 3.1).

``calibrate(images, board=(9, 6), square=0.025)``: inner-corner grid of
``board`` (columns x rows), squares of ``square`` m.  For each image,
``findChessboardCorners`` then ``cornerSubPix``; ``calibrateCamera`` gives
the intrinsics (OpenCV's model has no skew, so gamma = 0), five distortion
coefficients and each board's pose.  As in the paper, the board of the *last*
image lies on the world frame: its pose is ``[R | t]`` from world to camera.
OpenCV may number the corners from either end of the grid, so the world
frame is fixed by the board itself: x along the 9 corners of a row, y along
the 6 of a column, z out of the board towards the camera (up from the
table), origin at the inner corner whose outer diagonal square is black
(print the board so that this corner marks the world origin).
:func:`render_board` draws a synthetic board image for tests and checks.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import yaml

from hrc_viz.perception.camera import Camera


class CalibrationError(ValueError):
    """Calibration input that cannot be used, named."""


def board_points(board: tuple[int, int], square: float) -> np.ndarray:
    """Inner corners (cols * rows, 3) m in the board frame, row by row, as OpenCV orders them."""
    cols, rows = board
    grid = np.mgrid[0:cols, 0:rows].T.reshape(-1, 2)
    return np.hstack([grid * square, np.zeros((len(grid), 1))]).astype(np.float32)


@dataclass(frozen=True)
class Calibration:
    camera: Camera
    distortion: np.ndarray
    image_size: tuple[int, int]  # (width, height) px
    rms: float  # px, reprojection error over all corners
    n_images: int

    def save(self, path: str | Path) -> None:
        A = self.camera.A
        data = {
            "image_size": list(self.image_size),
            "intrinsics": {
                "alpha": float(A[0, 0]),
                "beta": float(A[1, 1]),
                "u0": float(A[0, 2]),
                "v0": float(A[1, 2]),
                "gamma": float(A[0, 1]),
            },
            "distortion": [float(d) for d in self.distortion],
            "R": self.camera.R.tolist(),
            "t": self.camera.t.tolist(),
            "reprojection_rms_px": float(self.rms),
            "images": self.n_images,
        }
        Path(path).write_text(
            "# camera calibration (hrc_viz.perception); R, t: world -> camera, metres\n"
            + yaml.safe_dump(data, sort_keys=False)
        )


def load_camera(path: str | Path) -> Camera:
    """The camera of a file written by :meth:`Calibration.save`."""
    try:
        data = yaml.safe_load(Path(path).read_text())
        i = data["intrinsics"]
        A = np.array(
            [[i["alpha"], i["gamma"], i["u0"]], [0.0, i["beta"], i["v0"]], [0.0, 0.0, 1.0]]
        )
        return Camera(A, np.array(data["R"], float), np.array(data["t"], float))
    except FileNotFoundError:
        raise CalibrationError(f"camera file not found: {path}") from None
    except (KeyError, TypeError, yaml.YAMLError) as exc:
        raise CalibrationError(
            f"{path}: not a camera file from `python -m hrc_viz.perception calibrate` ({exc})"
        ) from None


def find_corners(image: np.ndarray, board: tuple[int, int]) -> np.ndarray | None:
    """Sub-pixel inner corners (n, 1, 2) of ``board`` in a BGR or grey image, or ``None`` if the board is not found."""
    grey = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    found, corners = cv2.findChessboardCorners(
        grey, board, flags=cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
    )
    if not found:
        return None
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 100, 1e-4)
    return cv2.cornerSubPix(grey, corners, (5, 5), (-1, -1), criteria)


def calibrate(
    images: list[np.ndarray],
    board: tuple[int, int] = (9, 6),
    square: float = 0.025,
    names: list[str] | None = None,
) -> Calibration:
    """Zhang's method over ``images`` (the last one's board is the world frame)."""
    if len(images) < 3:
        raise CalibrationError(f"need at least 3 board images, got {len(images)}")
    names = names or [f"image {i}" for i in range(len(images))]
    size = images[0].shape[1], images[0].shape[0]
    object_points, image_points = [], []
    for image, name in zip(images, names):
        if (image.shape[1], image.shape[0]) != size:
            raise CalibrationError(
                f"{name}: size {image.shape[1]}x{image.shape[0]} differs from the first image's {size[0]}x{size[1]}"
            )
        corners = find_corners(image, board)
        if corners is None:
            if name == names[-1]:
                raise CalibrationError(
                    f"{name}: no {board[0]}x{board[1]} board found, and the last image defines the world frame"
                )
            print(f"warning: {name}: no {board[0]}x{board[1]} board found; skipped")
            continue
        object_points.append(board_points(board, square))
        image_points.append(corners)
    if len(image_points) < 3:
        raise CalibrationError(
            f"the board was found in only {len(image_points)} images; need at least 3"
        )
    rms, A, distortion, _, _ = cv2.calibrateCamera(object_points, image_points, size, None, None)
    grey = images[-1] if images[-1].ndim == 2 else cv2.cvtColor(images[-1], cv2.COLOR_BGR2GRAY)
    R, t = _world_pose(grey, image_points[-1], board, square, A, distortion)
    return Calibration(Camera(A, R, t), distortion.ravel(), size, float(rms), len(image_points))


def _world_pose(grey, corners, board, square, A, distortion) -> tuple[np.ndarray, np.ndarray]:
    """The last board's pose in the canonical corner order (see the module docstring)."""
    cols, rows = board
    grid = corners.reshape(rows, cols, 2)
    objects = board_points(board, square)
    origin_square = np.array([[-0.5 * square, -0.5 * square, 0.0]], np.float32)
    for candidate in (grid, grid[::-1, ::-1], grid[::-1, :], grid[:, ::-1]):
        ok, rvec, tvec = cv2.solvePnP(
            objects, candidate.reshape(-1, 1, 2).astype(np.float32), A, distortion
        )
        if not ok:
            continue
        R, _ = cv2.Rodrigues(rvec)
        if (
            R[2, 2] >= 0.0
        ):  # board z must point towards the camera (a mirrored numbering fails this)
            continue
        pixel, _ = cv2.projectPoints(origin_square, rvec, tvec, A, distortion)
        u, v = np.round(pixel.ravel()).astype(int)
        if 0 <= v < grey.shape[0] and 0 <= u < grey.shape[1] and grey[v, u] < 128:
            return R, tvec.ravel()
    raise CalibrationError(
        "could not tell the world origin corner of the last board (its outer diagonal square must be black)"
    )


def render_board(
    camera: Camera,
    board: tuple[int, int],
    square: float,
    size: tuple[int, int],
    board_to_world: tuple[np.ndarray, np.ndarray] | None = None,
    supersample: int = 4,
) -> np.ndarray:
    """A synthetic grey image (H, W) of a chessboard seen by ``camera`` (no distortion), anti-aliased.

    ``board_to_world = (R_b, t_b)`` places the board (identity: the board is the world frame).  The board has
    ``board + 1`` squares per side and a white margin of one square, like a printed board.
    """
    R_b, t_b = board_to_world if board_to_world is not None else (np.eye(3), np.zeros(3))
    cols, rows = board
    W, H = size
    k = supersample
    img = np.full((H * k, W * k), 60, np.uint8)  # grey background

    def pixels(points_board: np.ndarray) -> np.ndarray:
        world = points_board @ R_b.T + t_b
        uv, z = camera.project(world)
        if np.any(z <= 0):
            raise ValueError("board behind the camera")
        return np.round((uv + 0.5) * k - 0.5).astype(np.int32)

    def quad(x0, y0, x1, y1) -> np.ndarray:
        return np.array([[x0, y0, 0], [x1, y0, 0], [x1, y1, 0], [x0, y1, 0]], float)

    # white sheet: squares from -1 .. cols (inner corners 0 .. cols-1) plus a margin square
    cv2.fillPoly(
        img, [pixels(quad(-2 * square, -2 * square, (cols + 1) * square, (rows + 1) * square))], 255
    )
    for i in range(-1, cols):
        for j in range(-1, rows):
            if (i + j) % 2 == 0:
                q = quad(i * square, j * square, (i + 1) * square, (j + 1) * square)
                cv2.fillPoly(img, [pixels(q)], 0)
    return cv2.resize(img, (W, H), interpolation=cv2.INTER_AREA)
