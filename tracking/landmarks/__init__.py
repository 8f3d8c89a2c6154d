"""Landmarks in camera frames: AprilTags and two-colour circles on the calibration fixture."""
