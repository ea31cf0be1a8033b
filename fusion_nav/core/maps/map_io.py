"""Occupancy maps from and to Nav2 map_server files (YAML + PGM/PNG image).

The YAML keys are those of nav2_map_server: ``image`` (relative to the YAML file, or
absolute), ``resolution`` [m/cell], ``origin`` [x [m], y [m], yaw [rad]], ``negate``,
``occupied_thresh``, ``free_thresh`` and the optional ``mode`` (``trinary`` by default,
``scale`` or ``raw``). A pixel of brightness ``v`` (0..255, the mean of the colour channels)
has the occupancy probability ``p = (255 - v) / 255`` (``v / 255`` when ``negate``):

* ``trinary``: ``p >= occupied_thresh`` -> 100, ``p <= free_thresh`` -> 0, else -1.
  With an alpha channel the alpha value is averaged in with the colour channels, as Nav2 does.
* ``scale``: a transparent pixel -> -1; free and occupied as in trinary; in between
  ``rint((p - free) / (occupied - free) * 100)``.
* ``raw``: the value is ``v`` itself (negate ignored, as Nav2), and ``v > 100`` -> -1.

Nav2 itself compares with strict inequalities (``p > occupied_thresh``); this module uses the
inclusive form of the project's specification, which differs only for a pixel whose ``p``
equals a threshold exactly.

:func:`read_map` returns these values exactly as map_server would publish them
(:class:`MapFile`). :func:`load_map` turns them into a :class:`GridMap`, which holds only
free/occupied/unknown: the cost values 1..99 of ``scale`` and ``raw`` maps are classified by
the thresholds on ``value / 100`` (``raw``) or are unknown (``scale``).
Image row 0 is the top of the map (largest y); the data are flipped to OccupancyGrid order.
"""
from __future__ import annotations

from dataclasses import dataclass
import math
import os
from pathlib import Path
import re
import tempfile

import numpy as np
from PIL import Image, UnidentifiedImageError
import yaml

from ..errors import MapError
from .grid import FREE, MAX_COORDINATE, MAX_RESOLUTION, MIN_RESOLUTION, OCCUPIED, UNKNOWN, GridMap

MODES = ('trinary', 'scale', 'raw')
#: Pixel values and thresholds written by :func:`save_map` (those of nav2 map_saver).
SAVE_FREE, SAVE_OCCUPIED, SAVE_UNKNOWN = 254, 0, 205
SAVE_OCCUPIED_THRESH, SAVE_FREE_THRESH = 0.65, 0.196


@dataclass(frozen=True, eq=False)
class MapFile:
    """A map as nav2 map_server reads it: ``values`` (H, W) int8 in OccupancyGrid order
    (row 0 = smallest y), 0..100 or -1, plus the YAML metadata."""

    values: np.ndarray
    resolution: float
    origin: tuple[float, float, float]
    mode: str
    negate: bool
    occupied_thresh: float
    free_thresh: float
    yaml_path: str
    image_path: str


_YAML12_FLOAT = re.compile(r'[-+]?(\.[0-9]+|[0-9]+(\.[0-9]*)?)([eE][-+]?[0-9]+)?')


def _fail(path: Path | str, field: str, message: str) -> MapError:
    return MapError(f'{path}: {field}: {message}')


def _number(doc: dict, key: str, path: Path) -> float:
    if key not in doc:
        raise _fail(path, key, 'missing key')
    value = doc[key]
    if isinstance(value, str) and _YAML12_FLOAT.fullmatch(value.strip()):
        value = float(value)           # '1e-3': a number to YAML 1.2 (and yaml-cpp), not 1.1
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise _fail(path, key, f'must be a number, got {value!r}')
    value = float(value)
    if not math.isfinite(value):
        raise _fail(path, key, f'must be finite, got {value!r}')
    return value


def read_text(path: Path, encoding: str = 'utf-8', what: str = 'map file') -> str:
    """The text of ``path``; a missing or unreadable file is one MapError naming it."""
    try:
        return path.read_text(encoding=encoding)
    except FileNotFoundError:
        raise MapError(f'{path}: {what} not found') from None
    except (OSError, UnicodeDecodeError) as exc:
        raise MapError(f'{path}: cannot read the {what} ({exc})') from None


def _parse_yaml(path: Path) -> dict:
    text = read_text(path)
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        where = getattr(exc, 'problem_mark', None)
        at = f' at line {where.line + 1}, column {where.column + 1}' if where is not None else ''
        reason = getattr(exc, 'problem', None) or str(exc).splitlines()[0]
        raise MapError(f'{path}: not valid YAML{at}: {reason}') from None
    if not isinstance(doc, dict):
        raise MapError(f'{path}: the map YAML must be a mapping of keys, got {type(doc).__name__}')
    return doc


def _parse_metadata(doc: dict, path: Path) -> dict:
    """Validate the map_server keys of ``doc`` (read from ``path``)."""
    image = doc.get('image')
    if 'image' not in doc:
        raise _fail(path, 'image', 'missing key')
    if not isinstance(image, str) or not image.strip():
        raise _fail(path, 'image', f'must be a non-empty file name, got {image!r}')
    image_path = Path(os.path.expanduser(image))
    if not image_path.is_absolute():
        image_path = path.parent / image_path

    resolution = _number(doc, 'resolution', path)
    if not (MIN_RESOLUTION <= resolution <= MAX_RESOLUTION):
        raise _fail(path, 'resolution', f'must be {MIN_RESOLUTION:g} to {MAX_RESOLUTION:g} '
                                        f'[m/cell], got {resolution!r}')

    if 'origin' not in doc:
        raise _fail(path, 'origin', 'missing key')
    origin = doc['origin']
    if not isinstance(origin, (list, tuple)) or len(origin) != 3:
        raise _fail(path, 'origin', f'must be a list [x, y, yaw] of 3 numbers, got {origin!r}')
    origin = tuple(_number({'origin': v}, 'origin', path) for v in origin)
    if max(abs(origin[0]), abs(origin[1])) > MAX_COORDINATE:
        raise _fail(path, 'origin',
                    f'x and y must be within +-{MAX_COORDINATE:g} m, got {origin!r}')

    if 'negate' not in doc:
        raise _fail(path, 'negate', 'missing key')
    negate = doc['negate']
    if isinstance(negate, bool):
        pass
    elif isinstance(negate, int) and negate in (0, 1):
        negate = bool(negate)
    else:
        raise _fail(path, 'negate', f'must be 0, 1, true or false, got {negate!r}')

    occupied = _number(doc, 'occupied_thresh', path)
    free = _number(doc, 'free_thresh', path)
    for key, value in (('occupied_thresh', occupied), ('free_thresh', free)):
        if not 0.0 <= value <= 1.0:
            raise _fail(path, key, f'must lie in [0, 1], got {value!r}')
    if free >= occupied:
        raise _fail(path, 'free_thresh',
                    f'must be smaller than occupied_thresh ({free!r} >= {occupied!r})')

    mode = doc.get('mode', 'trinary')
    if mode not in MODES:
        raise _fail(path, 'mode', f'must be one of {", ".join(MODES)}, got {mode!r}')
    return dict(image_path=image_path, resolution=resolution, origin=origin, negate=negate,
                occupied_thresh=occupied, free_thresh=free, mode=mode)


def _read_channels(image_path: Path, yaml_path: Path) -> tuple[np.ndarray, np.ndarray | None]:
    """Brightness of each pixel in [0, 255] (mean of the colour channels), image row order,
    and the alpha channel in [0, 255] or None."""
    try:
        with Image.open(image_path) as img:
            img.load()
            if img.mode == '1':
                img = img.convert('L')
            elif img.mode in ('P', 'PA'):
                img = img.convert('RGBA' if 'transparency' in img.info or img.mode == 'PA'
                                  else 'RGB')
            elif img.mode not in ('L', 'LA', 'RGB', 'RGBA', 'I', 'I;16', 'I;16B', 'I;16L'):
                img = img.convert('RGB')
            mode = img.mode
            pixels = np.asarray(img)
    except FileNotFoundError:
        raise _fail(yaml_path, 'image', f'image file {image_path} not found') from None
    except (UnidentifiedImageError, OSError, ValueError, Image.DecompressionBombError) as exc:
        raise _fail(yaml_path, 'image', f'cannot read image {image_path} ({exc})') from None
    if mode.startswith('I'):  # 16-bit grey: scale to 0..255 like ImageMagick's quantum
        return np.clip(pixels.astype(np.float64), 0, 65535) * (255.0 / 65535.0), None
    pixels = pixels.astype(np.float64)
    if mode == 'L':
        return pixels, None
    if mode == 'LA':
        return pixels[..., 0], pixels[..., 1]
    if mode == 'RGB':
        return pixels.mean(axis=-1), None
    return pixels[..., :3].mean(axis=-1), pixels[..., 3]


def _classify(values: np.ndarray, occupied_thresh: float, free_thresh: float,
              p: np.ndarray) -> np.ndarray:
    """Trinary classification of occupancy probabilities ``p`` into ``values`` (in place)."""
    values[p >= occupied_thresh] = OCCUPIED
    values[p <= free_thresh] = FREE
    return values


def read_map(path: str | os.PathLike) -> MapFile:
    """Read a Nav2 map YAML and its image; values exactly as map_server publishes them."""
    yaml_path = Path(path)
    meta = _parse_metadata(_parse_yaml(yaml_path), yaml_path)
    image_path = meta['image_path']
    shade, alpha = _read_channels(image_path, yaml_path)
    mode, occ_th, free_th = meta['mode'], meta['occupied_thresh'], meta['free_thresh']
    if mode == 'raw':
        rounded = np.rint(shade)
        values = np.where(rounded <= OCCUPIED, rounded, UNKNOWN).astype(np.int8)
    else:
        if mode == 'trinary' and alpha is not None:
            shade = (shade * 3.0 + alpha) / 4.0
        p = shade / 255.0 if meta['negate'] else (255.0 - shade) / 255.0
        values = np.full(p.shape, UNKNOWN, dtype=np.int8)
        if mode == 'scale':
            between = np.rint((p - free_th) / (occ_th - free_th) * 100.0)
            inside = (p > free_th) & (p < occ_th)
            values[inside] = np.clip(between[inside], 0, 100).astype(np.int8)
        _classify(values, occ_th, free_th, p)
        if mode == 'scale' and alpha is not None:
            values[alpha < 255] = UNKNOWN
    return MapFile(values=np.ascontiguousarray(values[::-1]), resolution=meta['resolution'],
                   origin=meta['origin'], mode=mode, negate=meta['negate'],
                   occupied_thresh=occ_th, free_thresh=free_th,
                   yaml_path=str(yaml_path), image_path=str(image_path))


def to_trinary(map_file: MapFile) -> np.ndarray:
    """Free/occupied/unknown of a :class:`MapFile`: cost values 1..99 are classified by the
    thresholds on ``value / 100`` in ``raw`` mode and are unknown in ``scale`` mode."""
    values = map_file.values
    out = np.where((values == FREE) | (values == OCCUPIED), values, UNKNOWN).astype(np.int8)
    if map_file.mode == 'raw':
        cost = (values >= 1) & (values <= 99)
        p = np.where(cost, values / 100.0, np.nan)
        out[cost & (p >= map_file.occupied_thresh)] = OCCUPIED
        out[cost & (p <= map_file.free_thresh)] = FREE
    return out


def load_map(path: str | os.PathLike) -> GridMap:
    """Load a Nav2 map YAML into a :class:`GridMap`; any problem -> :class:`MapError`."""
    map_file = read_map(path)
    return GridMap(to_trinary(map_file), map_file.resolution, map_file.origin, source=str(path))


def _atomic_write(target: Path, write) -> None:
    fd, tmp = tempfile.mkstemp(prefix=f'.{target.name}.', dir=target.parent)
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, 0o644)
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def save_map(grid: GridMap, yaml_path: str | os.PathLike, image_name: str | None = None,
             comment: str | None = None) -> Path:
    """Write ``grid`` as a trinary Nav2 map: YAML + 8-bit PGM (free 254, occupied 0,
    unknown 205; thresholds 0.65/0.196 as nav2 map_saver). ``image_name`` (default: the YAML
    name with ``.pgm``) is stored relative to the YAML file. ``comment`` lines head the YAML.
    Returns the image path."""
    yaml_path = Path(yaml_path)
    name = image_name if image_name is not None else yaml_path.with_suffix('.pgm').name
    image_path = Path(name) if Path(name).is_absolute() else yaml_path.parent / name
    data = np.asarray(grid.data)
    pixels = np.full(data.shape, SAVE_UNKNOWN, dtype=np.uint8)
    pixels[data == FREE] = SAVE_FREE
    pixels[data == OCCUPIED] = SAVE_OCCUPIED
    header = ''.join(f'# {line}\n' if line else '#\n' for line in (comment or '').splitlines())
    body = yaml.safe_dump({
        'image': name,
        'mode': 'trinary',
        'resolution': float(grid.resolution),
        'origin': [float(v) for v in grid.origin],
        'negate': 0,
        'occupied_thresh': SAVE_OCCUPIED_THRESH,
        'free_thresh': SAVE_FREE_THRESH,
    }, sort_keys=False, default_flow_style=None)
    try:
        _atomic_write(image_path, lambda tmp: Image.fromarray(np.ascontiguousarray(pixels[::-1]))
                      .save(tmp, format='PPM'))
        _atomic_write(yaml_path, lambda tmp: Path(tmp).write_text(header + body, encoding='utf-8'))
    except (OSError, ValueError) as exc:
        raise MapError(f'{yaml_path}: cannot write the map ({exc})') from None
    return image_path
