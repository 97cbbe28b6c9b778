"""The board's AprilTags as data (DOMAIN.md) and their images, shared by the sim (textures) and
calibration (known 3-D corners).

``TAG_SIZE`` is the edge of the tag's black-bordered square (the AprilTag convention), in metres.
"""

from __future__ import annotations

import numpy as np

#: tag id -> (x, y) centre on the board, metres, world frame (+x right, +y forward)
BOARD_TAGS: dict[int, tuple[float, float]] = {
    1: (-0.250, -0.025),
    2: (0.250, -0.025),
    3: (0.250, 0.275),
    4: (-0.250, 0.275),
}
TAG_SIZE = 0.025
DEFAULT_FAMILY = "tag36h11"
FAMILIES = ("tag36h11", "tagStandard41h12")


def tag_image(tag_id: int, family: str = DEFAULT_FAMILY, cell_pixels: int = 8) -> tuple[np.ndarray, float]:
    """Greyscale image of one tag including its white quiet border, and the fraction of the image
    edge that the black-bordered square spans (so a texture can be scaled to put TAG_SIZE there).
    """
    if family == "tag36h11":
        import cv2

        dictionary = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11)
        inner = cv2.aruco.generateImageMarker(dictionary, int(tag_id), 8 * cell_pixels, borderBits=1)
        image = np.pad(inner, cell_pixels, constant_values=255)  # 10 x 10 cells, black square 8 x 8
        return image, 8.0 / 10.0
    raise ValueError(f"tag family {family!r} has no image generator yet (known: tag36h11)")
