"""Vision: AprilTag board layout and tag images, camera calibration, block detection."""
