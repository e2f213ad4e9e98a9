"""A tiny hand-made Cornell tree with known answers, written file by file.

It deliberately does not use graspdata's writer, so reader tests do not test the
writer against itself. Images are 40 x 60 pixels, ids 195..208 span folders 01 and 02.

Known answers:
- every scored image has 5 horizontal positive rectangles of opening widths
  ``score + (-2, -1, 0, 1, 2)`` (mean of the 5 largest = score) plus two short ones
  (3 and 4 px) that must not count;
- image 201 has only a NaN rectangle (counted, skipped) -> no positives;
- object counts: objects 3 and 7 have two images, nine objects have one;
- image 208 has no z.txt line.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image

ROWS, COLS = 40, 60
JAW = 4


@dataclass(frozen=True)
class FixtureImage:
    image_id: int
    score: int | None  # mean of the 5 largest opening widths, None: no positives
    object_id: int | None
    category: str | None


IMAGES = (
    FixtureImage(195, 20, 7, "bowl"),
    FixtureImage(196, 12, 3, "mug"),
    FixtureImage(197, 30, 7, "bowl"),
    FixtureImage(198, 16, 3, "mug"),
    FixtureImage(199, 26, 1, "apple"),
    FixtureImage(200, 10, 2, "box"),
    FixtureImage(201, None, 4, "pen"),
    FixtureImage(202, 34, 5, "gizmo"),
    FixtureImage(203, 14, 6, "box"),
    FixtureImage(204, 24, 8, "pen"),
    FixtureImage(205, 18, 9, "apple"),
    FixtureImage(206, 28, 10, "spatula"),
    FixtureImage(207, 22, 11, "frisbee"),
    FixtureImage(208, 32, None, None),
)

# Scored images by score: 200(10) 196(12) 203(14) 198(16) 205(18) 195(20) 207(22)
# 204(24) 199(26) 206(28) 197(30) 208(32) 202(34): 13 images -> Width-5 sizes 3,3,3,2,2.
WIDTH5_TASKS = (
    (196, 200, 203),
    (195, 198, 205),
    (199, 204, 207),
    (197, 206),
    (202, 208),
)
WIDTH10_TASKS = (
    (196, 200),
    (198, 203),
    (195, 205),
    (207,),
    (204,),
    (199,),
    (206,),
    (197,),
    (208,),
    (202,),
)
# Object: 3 and 7 have 2 images (3 first: smaller id), then single-image objects by id;
# object 4's only image (201) has no positive rectangle, so 10 objects are left and the
# largest single-image object (11) is selected too.
OBJECT_TASKS = (
    (3, (196, 198)),
    (7, (195, 197)),
    (1, (199,)),
    (2, (200,)),
    (5, (202,)),
    (6, (203,)),
    (8, (204,)),
    (9, (205,)),
    (10, (206,)),
    (11, (207,)),
)
# Shape with the shipped map; 'gizmo' is not in it; 201 (no positives) is left out.
SHAPE_TASKS = {
    "rectangular": (200, 203),
    "rim": (195, 197, 207),
    "long": (204,),
    "round": (199, 205),
    "handle": (196, 198, 206),
}


def opening_widths(score: int) -> list[int]:
    return [score - 2, score - 1, score, score + 1, score + 2, 3, 4]


def rectangle_lines(widths: list[int], col: int = 5) -> str:
    """Horizontal rectangles: p0 -> p1 along the opening, p1 -> p2 along the jaw."""
    lines = []
    for number, width in enumerate(widths):
        row = 2 + number * 5
        corners = [(row, col), (row, col + width), (row + JAW, col + width), (row + JAW, col)]
        lines += [f"{c} {r}" for r, c in corners]  # Cornell files are 'x y' = 'col row'
    return "\n".join(lines) + "\n"


def point_grid(image_id: int) -> np.ndarray:
    """Known points in mm; pixels in column 0 are missing."""
    rows, cols = np.indices((ROWS, COLS), dtype=float)
    grid = np.stack([cols * 2.0 + image_id, rows * 3.0 - 50.0, 600.0 + rows + cols], axis=-1)
    grid[:, 0] = np.nan
    return grid


def pcd_lines(grid: np.ndarray) -> str:
    flat = grid.reshape(-1, 3)
    keep = np.flatnonzero(np.isfinite(flat).all(axis=1))
    header = [
        "# .PCD v.7 - Point Cloud Data file format",
        "VERSION .7",
        "FIELDS x y z rgb index",
        "SIZE 4 4 4 4 4",
        "TYPE F F F F U",
        "COUNT 1 1 1 1 1",
        f"WIDTH {keep.size}",
        "HEIGHT 1",
        "VIEWPOINT 0 0 0 1 0 0 0",
        f"POINTS {keep.size}",
        "DATA ascii",
    ]
    body = [f"{x:g} {y:g} {z:g} 0 {i}" for (x, y, z), i in zip(flat[keep], keep, strict=True)]
    return "\n".join(header + body) + "\n"


def rgb_image(image_id: int) -> np.ndarray:
    rng = np.random.default_rng(image_id)
    return rng.integers(0, 256, size=(ROWS, COLS, 3), dtype=np.uint8)


def write_tree(root: Path, with_labels: bool = True, flatten: bool = False) -> Path:
    """Write the fixture tree under ``root`` and return ``root``."""
    for image in IMAGES:
        folder = root if flatten else root / f"{image.image_id // 100:02d}"
        folder.mkdir(parents=True, exist_ok=True)
        stem = folder / f"pcd{image.image_id:04d}"
        Image.fromarray(rgb_image(image.image_id)).save(f"{stem}r.png")
        if image.score is None:
            positives = "nan 3\n10 3\n10 8\nnan 8\n"
        else:
            positives = rectangle_lines(opening_widths(image.score))
        Path(f"{stem}cpos.txt").write_text(positives)
        Path(f"{stem}cneg.txt").write_text(rectangle_lines([7], col=45))
        Path(f"{stem}.txt").write_text(pcd_lines(point_grid(image.image_id)))
    if with_labels:
        lines = []
        for image in IMAGES:
            if image.object_id is not None:
                line = f"{image.image_id:04d} {image.object_id} {image.category} pcdb_0001"
                lines += [line, line]  # the real z.txt repeats lines per image
        (root / "z.txt").write_text("\n".join(lines) + "\n")
    return root
