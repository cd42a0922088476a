"""Index-fingertip tracking on RGB-D frames: MediaPipe Hands landmark 8 -> depth at that pixel -> world point.

Per frame: MediaPipe Hands finds the hand in the colour frame and returns the
index fingertip (landmark 8) in normalised image coordinates; the pixel is
``(x W, y H)``.  The depth there is the median of the valid values (finite,
> 0) of the aligned depth image in a ``(2 r + 1)``-pixel square window
(``depth_window`` r, default 2: 5 x 5 pixels), robust to the holes and flying pixels at a
finger's edge.  No hand, or no valid depth in the window, gives ``None``: a
*missing* sample (NaN in a trajectory), never a zero.

MediaPipe is the optional ``camera`` extra (``make camera``, see
pyproject.toml); without it, :class:`HandTracker` raises a clear
:class:`PerceptionError` that says how to install it.
"""

from __future__ import annotations

import numpy as np

from hrc_viz.perception.camera import Camera

INDEX_FINGER_TIP = 8
INSTALL_HINT = (
    "MediaPipe is not installed; install the camera extra with `make camera` "
    "(pip install --no-deps mediapipe==0.10.14 beside pip install -e '.[camera]')"
)


class PerceptionError(RuntimeError):
    """A perception step that cannot run (a missing extra, a missing camera), named."""


def depth_at(depth_m: np.ndarray, u: float, v: float, radius: int) -> float | None:
    """Median of the valid depths (finite, > 0, metres) in the window around pixel ``(u, v)``; ``None`` if none."""
    if depth_m.ndim != 2:
        raise ValueError(f"depth image must be (H, W), got shape {depth_m.shape}")
    h, w = depth_m.shape
    cu, cv = int(round(u)), int(round(v))
    if not (0 <= cu < w and 0 <= cv < h):
        return None
    window = depth_m[
        max(0, cv - radius) : cv + radius + 1, max(0, cu - radius) : cu + radius + 1
    ].astype(float)
    valid = window[np.isfinite(window) & (window > 0.0)]
    return float(np.median(valid)) if valid.size else None


class HandTracker:
    """Landmark 8 of MediaPipe Hands on BGR frames, lifted to the world with the aligned depth image."""

    def __init__(
        self,
        camera: Camera,
        depth_window: int = 2,
        min_detection_confidence: float = 0.5,
        static_image_mode: bool = False,
    ) -> None:
        try:
            import mediapipe as mp
        except ImportError:
            raise PerceptionError(INSTALL_HINT) from None
        self.camera = camera
        self.depth_window = depth_window
        self._hands = mp.solutions.hands.Hands(
            static_image_mode=static_image_mode,
            max_num_hands=1,
            min_detection_confidence=min_detection_confidence,
        )

    def fingertip_pixel(self, color_bgr: np.ndarray) -> tuple[float, float] | None:
        """Pixel ``(u, v)`` of the index fingertip in a BGR frame (H, W, 3), or ``None`` without a hand."""
        if color_bgr.ndim != 3 or color_bgr.shape[2] != 3 or color_bgr.dtype != np.uint8:
            raise ValueError(
                f"colour frame must be (H, W, 3) uint8 BGR, got {color_bgr.shape} {color_bgr.dtype}"
            )
        result = self._hands.process(np.ascontiguousarray(color_bgr[:, :, ::-1]))
        if not result.multi_hand_landmarks:
            return None
        tip = result.multi_hand_landmarks[0].landmark[INDEX_FINGER_TIP]
        h, w = color_bgr.shape[:2]
        return tip.x * w, tip.y * h

    def track(self, color_bgr: np.ndarray, depth_m: np.ndarray) -> np.ndarray | None:
        """The fingertip's world position (3,) m, or ``None`` (no hand, or no valid depth there)."""
        pixel = self.fingertip_pixel(color_bgr)
        if pixel is None:
            return None
        z = depth_at(depth_m, *pixel, self.depth_window)
        return None if z is None else self.camera.pixel_to_world(pixel[0], pixel[1], z)

    def close(self) -> None:
        self._hands.close()
