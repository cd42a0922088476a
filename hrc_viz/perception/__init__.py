"""Perception: the camera model and Zhang calibration (OpenCV), MediaPipe fingertip tracking on RGB-D, camera sources."""
