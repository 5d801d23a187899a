"""Write the built-in corridor map (issue 13): ``src/quadcbf/scenarios/builtin/corridor.png``.

A 10 m × 10 m map at 0.1 m/pixel (100 × 100 pixels): two 0.2 m walls parallel to the
diagonal from (1, 1) to (9, 9), 2 m apart, from 2 m to 11 m along it, and three blocks off
the corridor. Deterministic (no randomness): ``python scripts/make_corridor_map.py``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from quadcbf.world.occupancy import write_png

RESOLUTION = 0.1
SIZE = 100
OUT = Path(__file__).resolve().parents[1] / "src/quadcbf/scenarios/builtin/corridor.png"


def grid() -> np.ndarray:
    rows, cols = np.mgrid[0:SIZE, 0:SIZE]
    y = (cols + 0.5) * RESOLUTION
    z = (SIZE - 1 - rows + 0.5) * RESOLUTION
    along = (y + z) / np.sqrt(2.0)  # distance along the diagonal
    across = (z - y) / np.sqrt(2.0)  # signed distance from it
    walls = (np.abs(np.abs(across) - 1.1) <= 0.1) & (along >= 3.5) & (along <= 11.0)
    blocks = np.zeros_like(walls)
    for cy, cz in ((8.0, 2.0), (2.0, 8.0), (8.5, 4.5)):
        blocks |= (np.abs(y - cy) <= 0.4) & (np.abs(z - cz) <= 0.4)
    return walls | blocks


if __name__ == "__main__":
    write_png(grid(), OUT)
    print(OUT)
