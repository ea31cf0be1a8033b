"""MovingAI grid benchmark files (Sturtevant): ``.map`` grids and ``.scen`` scenarios.

A ``.map`` has four header lines (``type octile``, ``height H``, ``width W``, ``map``) and then
H rows of W characters; ``.``, ``G``, ``S`` are passable, ``@``, ``O``, ``T``, ``W`` blocked.
MovingAI's x is the column and y the row counted from the *top*. The map is loaded with
resolution 1 m and origin (0, 0, 0), so MovingAI cell (x, y) is grid cell (x, H-1-y) and its
centre is the world point (x + 0.5, H - 1 - y + 0.5).

A ``.scen`` has a ``version`` line and then rows of ``bucket map width height sx sy gx gy
optimal_length``; the optimal length is for 8-connected moves of cost 1 and sqrt(2) without
corner cutting.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..errors import MapError
from .grid import FREE, OCCUPIED, GridMap
from .map_io import read_text

PASSABLE = '.GS'
BLOCKED = '@OTW'

#: One row of a ``.scen`` file (coordinates in MovingAI convention, origin top-left).
SCENARIO_DTYPE = np.dtype([
    ('bucket', np.int32), ('map', 'U256'), ('width', np.int32), ('height', np.int32),
    ('start_x', np.int32), ('start_y', np.int32), ('goal_x', np.int32), ('goal_y', np.int32),
    ('optimal_length', np.float64),
])


def _read_lines(path: Path) -> list[str]:
    text = read_text(path, encoding='ascii', what='file')
    return text.splitlines()          # tolerates CRLF and a missing final newline


def _char_lut() -> np.ndarray:
    lut = np.full(256, -2, dtype=np.int16)          # -2: not a map character
    lut[np.frombuffer(PASSABLE.encode(), np.uint8)] = FREE
    lut[np.frombuffer(BLOCKED.encode(), np.uint8)] = OCCUPIED
    return lut


def load_movingai_map(path: str | os.PathLike) -> GridMap:
    """Read a MovingAI ``.map`` into a GridMap (resolution 1, origin (0, 0, 0))."""
    path = Path(path)
    lines = _read_lines(path)
    header: dict[str, str] = {}
    body_start = None
    for n, line in enumerate(lines[:8]):
        words = line.split()
        if words == ['map']:
            body_start = n + 1
            break
        if len(words) != 2:
            raise MapError(f'{path}: line {n + 1}: header line must be "key value", got {line!r}')
        header[words[0].lower()] = words[1]
    if body_start is None:
        raise MapError(f'{path}: header: no "map" line in the first 8 lines')
    if header.get('type', 'octile') != 'octile':
        raise MapError(f'{path}: type: only "octile" maps are supported, got {header["type"]!r}')
    size = {}
    for key in ('height', 'width'):
        if key not in header:
            raise MapError(f'{path}: {key}: missing header line')
        try:
            size[key] = int(header[key])
        except ValueError:
            raise MapError(f'{path}: {key}: must be an integer, got {header[key]!r}') from None
        if size[key] <= 0:
            raise MapError(f'{path}: {key}: must be > 0, got {size[key]}')
    height, width = size['height'], size['width']
    rows = lines[body_start:]
    while rows and not rows[-1].strip():
        rows.pop()
    if len(rows) != height:
        raise MapError(f'{path}: height: header says {height} rows, the file has {len(rows)}')
    for n, row in enumerate(rows):
        if len(row) != width:
            raise MapError(f'{path}: line {body_start + n + 1}: row has {len(row)} characters, '
                           f'width is {width}')
    chars = np.frombuffer(''.join(rows).encode('ascii'), np.uint8).reshape(height, width)
    cells = _char_lut()[chars]
    bad = np.argwhere(cells == -2)
    if bad.size:
        r, c = bad[0]
        raise MapError(f'{path}: line {body_start + r + 1}, column {c + 1}: unknown map character '
                       f'{chr(chars[r, c])!r} (passable {PASSABLE!r}, blocked {BLOCKED!r})')
    return GridMap(cells[::-1].astype(np.int8), 1.0, (0.0, 0.0, 0.0), source=str(path))


def load_scenarios(path: str | os.PathLike) -> np.ndarray:
    """Read a MovingAI ``.scen`` into a structured array of :data:`SCENARIO_DTYPE`."""
    path = Path(path)
    lines = _read_lines(path)
    rows = []
    for n, line in enumerate(lines):
        words = line.split()
        if not words:
            continue
        if words[0].lower() == 'version':
            if n != 0 and rows:
                raise MapError(f'{path}: line {n + 1}: "version" must be the first line')
            continue
        if len(words) != 9:
            raise MapError(f'{path}: line {n + 1}: expected 9 fields (bucket map width height '
                           f'sx sy gx gy optimal_length), got {len(words)}')
        try:
            ints = [int(w) for w in (words[0], *words[2:8])]
            optimal = float(words[8])
        except ValueError:
            raise MapError(f'{path}: line {n + 1}: '
                           f'non-numeric field in {line.strip()!r}') from None
        bucket, w, h, sx, sy, gx, gy = ints
        if w <= 0 or h <= 0 or not (0 <= sx < w and 0 <= gx < w and 0 <= sy < h and 0 <= gy < h):
            raise MapError(f'{path}: line {n + 1}: start/goal outside the {w}x{h} map')
        if not np.isfinite(optimal) or optimal < 0.0:
            raise MapError(f'{path}: line {n + 1}: optimal_length must be finite and >= 0, '
                           f'got {words[8]!r}')
        rows.append((bucket, words[1], w, h, sx, sy, gx, gy, optimal))
    if not rows:
        raise MapError(f'{path}: no scenarios in the file')
    return np.array(rows, dtype=SCENARIO_DTYPE)


def scen_to_cells(height: int, x, y) -> np.ndarray:
    """MovingAI (x, y) (row from the top) to grid cells (N, 2) as (col i, row j), j = H-1-y."""
    x = np.asarray(x, dtype=np.int64)
    y = np.asarray(y, dtype=np.int64)
    return np.stack([x, height - 1 - y], axis=-1)


def scen_to_world(grid: GridMap, x, y) -> np.ndarray:
    """MovingAI (x, y) to world points (N, 2) [m]: the centres of the matching grid cells."""
    return grid.cell_to_world(scen_to_cells(grid.height, x, y))


def scenario_endpoints(grid: GridMap, scenarios: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start and goal world points (N, 2) [m] of ``scenarios`` on ``grid``.

    Raises MapError when the scenarios were made for a map of another size."""
    if ((scenarios['width'] != grid.width) | (scenarios['height'] != grid.height)).any():
        raise MapError(f'scenarios are for a map of another size than '
                       f'{grid.width}x{grid.height} ({grid.source})')
    start = scen_to_world(grid, scenarios['start_x'], scenarios['start_y'])
    goal = scen_to_world(grid, scenarios['goal_x'], scenarios['goal_y'])
    return start, goal
