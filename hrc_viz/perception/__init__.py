"""Perception: camera model, Zhang calibration (OpenCV), MediaPipe fingertip on RGB-D, camera sources."""
