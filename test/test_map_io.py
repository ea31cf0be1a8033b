"""Map I/O with Nav2 map_server semantics: modes, negate, thresholds, flip, bad files."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from PIL import Image
import pytest

from fusion_nav.core import GridMap, MapError, load_map, save_map
from fusion_nav.core.maps.map_io import read_map

SHARED = Path(__file__).resolve().parents[1].parent / 'shared'
ROSMAPS = SHARED / 'benchmarks' / 'rosmaps'


def write_pgm(path: Path, pixels: np.ndarray) -> None:
    """Binary P5 PGM written by hand (independent of the code under test)."""
    h, w = pixels.shape
    path.write_bytes(f'P5\n{w} {h}\n255\n'.encode() + np.asarray(pixels, np.uint8).tobytes())


def read_pgm(path: Path) -> np.ndarray:
    """A binary 8-bit P5: 'P5' width height 255 ('#' comments allowed), one whitespace, the
    bytes."""
    raw = path.read_bytes()
    tokens, pos = [], 0
    while len(tokens) < 4:
        if raw[pos:pos + 1].isspace():
            pos += 1
        elif raw[pos:pos + 1] == b'#':
            pos = raw.index(b'\n', pos) + 1
        else:
            end = pos
            while not raw[end:end + 1].isspace():
                end += 1
            tokens.append(raw[pos:end])
            pos = end
    assert tokens[0] == b'P5' and tokens[3] == b'255', raw[:20]
    w, h = int(tokens[1]), int(tokens[2])
    assert len(raw) == pos + 1 + w * h
    return np.frombuffer(raw, np.uint8, w * h, pos + 1).reshape(h, w)


def write_yaml(path: Path, image: str = 'map.pgm', **overrides) -> Path:
    keys = {'image': image, 'resolution': 0.05, 'origin': '[-1.0, 2.0, 0.0]', 'negate': 0,
            'occupied_thresh': 0.65, 'free_thresh': 0.196}
    keys.update(overrides)
    lines = [f'{k}: {v}' for k, v in keys.items() if v is not None]
    path.write_text('\n'.join(lines) + '\n')
    return path


def make_map(tmp_path: Path, pixels: np.ndarray, **overrides) -> Path:
    write_pgm(tmp_path / 'map.pgm', pixels)
    return write_yaml(tmp_path / 'map.yaml', **overrides)


ALL_GREYS = np.arange(256, dtype=np.uint8).reshape(16, 16)


def expected_trinary(v: np.ndarray, occ: float, free: float, negate: bool = False) -> np.ndarray:
    p = v.astype(float) / 255.0 if negate else (255.0 - v.astype(float)) / 255.0
    out = np.full(v.shape, -1, np.int8)
    out[p >= occ] = 100
    out[p <= free] = 0
    return out


@pytest.mark.parametrize('negate', [0, 1])
def test_trinary_every_grey_and_row_flip(tmp_path, negate):
    path = make_map(tmp_path, ALL_GREYS, negate=negate)
    grid = load_map(path)
    assert grid.data.shape == (16, 16)
    assert grid.resolution == 0.05 and grid.origin == (-1.0, 2.0, 0.0)
    expected = expected_trinary(ALL_GREYS, 0.65, 0.196, bool(negate))
    # image row 0 (top) becomes the last OccupancyGrid row
    np.testing.assert_array_equal(grid.data, expected[::-1])
    assert {0, 100, -1} <= set(np.unique(grid.data).tolist())


def test_row_flip_puts_top_of_image_at_largest_y(tmp_path):
    pixels = np.full((4, 3), 254, np.uint8)
    pixels[0, 2] = 0                              # top-right pixel occupied
    grid = load_map(make_map(tmp_path, pixels, origin='[0.0, 0.0, 0.0]', resolution=1.0))
    assert grid.data[3, 2] == 100 and (grid.data == 100).sum() == 1
    cell = grid.world_to_cell(np.array([2.5, 3.5]))
    assert tuple(cell) == (2, 3)


def test_thresholds_at_the_boundaries(tmp_path):
    # p = 153/255 = 0.6 and 51/255 = 0.2 exactly: inclusive thresholds
    pixels = np.array([[102, 103, 203, 204, 205]], np.uint8)
    grid = load_map(make_map(tmp_path, pixels, occupied_thresh=0.6, free_thresh=0.2))
    assert grid.data[0].tolist() == [100, -1, -1, 0, 0]


def test_grey_205_depends_on_free_thresh(tmp_path):
    pixels = np.full((2, 2), 205, np.uint8)
    assert (load_map(make_map(tmp_path, pixels, free_thresh=0.196)).data == -1).all()
    assert (load_map(make_map(tmp_path, pixels, free_thresh=0.25)).data == 0).all()


def test_scale_mode_values_and_transparency(tmp_path):
    lum = ALL_GREYS
    alpha = np.full(lum.shape, 255, np.uint8)
    alpha[0, :4] = 0
    alpha[1, 0] = 254
    Image.fromarray(np.stack([lum, alpha], axis=-1)).save(tmp_path / 'map.png')
    path = write_yaml(tmp_path / 'map.yaml', image='map.png', mode='scale',
                      occupied_thresh=0.65, free_thresh=0.25)
    values = read_map(path).values[::-1]          # back to image order
    p = (255.0 - lum) / 255.0
    expected = np.rint((p - 0.25) / (0.65 - 0.25) * 100.0)
    expected[p >= 0.65] = 100
    expected[p <= 0.25] = 0
    expected[alpha < 255] = -1
    np.testing.assert_array_equal(values, expected.astype(np.int8))
    assert ((values > 0) & (values < 100)).sum() > 50          # real in-between costs
    # the GridMap holds only free/occupied/unknown: in-between costs are unknown
    grid = load_map(path)
    trinary = np.where((expected == 0) | (expected == 100), expected, -1)
    np.testing.assert_array_equal(grid.data[::-1], trinary)


def test_raw_mode_keeps_values_and_ignores_negate(tmp_path):
    path = make_map(tmp_path, ALL_GREYS, mode='raw', negate=1,
                    occupied_thresh=0.65, free_thresh=0.25)
    values = read_map(path).values[::-1].astype(int)
    v = ALL_GREYS.astype(int)
    np.testing.assert_array_equal(values, np.where(v <= 100, v, -1))
    data = load_map(path).data[::-1]
    expected = np.where(v > 100, -1, np.where(v >= 65, 100, np.where(v <= 25, 0, -1)))
    np.testing.assert_array_equal(data, expected)


def test_png_colour_uses_mean_of_channels(tmp_path):
    rgb = np.zeros((1, 3, 3), np.uint8)
    rgb[0, 0] = (255, 255, 255)          # white: free
    rgb[0, 1] = (255, 0, 0)              # mean 85: p = 0.667 -> occupied
    rgb[0, 2] = (255, 255, 0)            # mean 170: p = 0.333 -> unknown
    Image.fromarray(rgb).save(tmp_path / 'map.png')
    grid = load_map(write_yaml(tmp_path / 'map.yaml', image='map.png'))
    assert grid.data[0].tolist() == [0, 100, -1]


def test_trinary_averages_alpha_in_like_nav2(tmp_path):
    rgba = np.zeros((1, 2, 4), np.uint8)
    rgba[0, 0] = (0, 0, 0, 255)          # opaque black: (0*3 + 255)/4 = 63.75 -> p 0.75 occupied
    rgba[0, 1] = (255, 255, 255, 0)      # transparent white: 191.25 -> p 0.25 unknown
    Image.fromarray(rgba).save(tmp_path / 'map.png')
    grid = load_map(write_yaml(tmp_path / 'map.yaml', image='map.png'))
    assert grid.data[0].tolist() == [100, -1]


def test_png_and_pgm_give_the_same_map(tmp_path):
    write_pgm(tmp_path / 'a.pgm', ALL_GREYS)
    Image.fromarray(ALL_GREYS).save(tmp_path / 'b.png')
    a = load_map(write_yaml(tmp_path / 'a.yaml', image='a.pgm'))
    b = load_map(write_yaml(tmp_path / 'b.yaml', image='b.png'))
    np.testing.assert_array_equal(a.data, b.data)


def test_16_bit_png_scales_like_8_bit(tmp_path):
    write_pgm(tmp_path / 'a.pgm', ALL_GREYS)
    Image.fromarray(ALL_GREYS.astype(np.uint16) * 257).save(tmp_path / 'b.png')
    assert Image.open(tmp_path / 'b.png').mode.startswith('I')
    a = load_map(write_yaml(tmp_path / 'a.yaml', image='a.pgm'))
    b = load_map(write_yaml(tmp_path / 'b.yaml', image='b.png'))
    np.testing.assert_array_equal(a.data, b.data)


def test_image_path_relative_to_yaml_and_absolute(tmp_path, monkeypatch):
    sub = tmp_path / 'maps'
    sub.mkdir()
    write_pgm(sub / 'map.pgm', ALL_GREYS)
    write_yaml(sub / 'rel.yaml')
    write_yaml(tmp_path / 'abs.yaml', image=str(sub / 'map.pgm'))
    monkeypatch.chdir(tmp_path.parent)
    np.testing.assert_array_equal(load_map(sub / 'rel.yaml').data,
                                  load_map(tmp_path / 'abs.yaml').data)


def test_round_trip(tmp_path):
    rng = np.random.default_rng(3)
    data = rng.choice(np.array([0, 100, -1], np.int8), size=(37, 53), p=[0.6, 0.3, 0.1])
    grid = GridMap(data, 0.025, (1.5, -2.25, 0.1))
    image = save_map(grid, tmp_path / 'out.yaml', comment='a test map\nsecond line')
    assert image == tmp_path / 'out.pgm' and image.exists()
    np.testing.assert_array_equal(read_pgm(image)[::-1],
                                  np.select([data == 0, data == 100], [254, 0], 205))
    back = load_map(tmp_path / 'out.yaml')
    np.testing.assert_array_equal(back.data, data)
    assert back.resolution == 0.025 and back.origin == (1.5, -2.25, 0.1)
    assert (tmp_path / 'out.yaml').read_text().startswith('# a test map\n# second line\n')
    save_map(grid, tmp_path / 'other.yaml', image_name='img.pgm')
    np.testing.assert_array_equal(load_map(tmp_path / 'other.yaml').data, data)


def test_save_to_missing_directory_is_a_map_error(tmp_path):
    grid = GridMap(np.zeros((2, 2), np.int8), 1.0)
    with pytest.raises(MapError, match='nowhere'):
        save_map(grid, tmp_path / 'nowhere' / 'm.yaml')


# --- bad files: one MapError naming the file and the field --------------------------------

BAD_KEYS = [
    ({'image': None}, 'image'),
    ({'image': "''"}, 'image'),
    ({'image': '[a, b]'}, 'image'),
    ({'resolution': None}, 'resolution'),
    ({'resolution': 0}, 'resolution'),
    ({'resolution': -0.05}, 'resolution'),
    ({'resolution': '.nan'}, 'resolution'),
    ({'resolution': '.inf'}, 'resolution'),
    ({'resolution': '"five cm"'}, 'resolution'),
    ({'resolution': 'true'}, 'resolution'),
    ({'origin': None}, 'origin'),
    ({'origin': '[0.0, 0.0]'}, 'origin'),
    ({'origin': '[0.0, 0.0, 0.0, 0.0]'}, 'origin'),
    ({'origin': '[0.0, .nan, 0.0]'}, 'origin'),
    ({'origin': '[0.0, x, 0.0]'}, 'origin'),
    ({'origin': '3.0'}, 'origin'),
    ({'negate': None}, 'negate'),
    ({'negate': 2}, 'negate'),
    ({'negate': 'maybe'}, 'negate'),
    ({'occupied_thresh': None}, 'occupied_thresh'),
    ({'occupied_thresh': 1.5}, 'occupied_thresh'),
    ({'occupied_thresh': '.nan'}, 'occupied_thresh'),
    ({'free_thresh': None}, 'free_thresh'),
    ({'free_thresh': -0.1}, 'free_thresh'),
    ({'free_thresh': 'low'}, 'free_thresh'),
    ({'free_thresh': 0.65}, 'free_thresh'),            # free >= occupied
    ({'free_thresh': 0.7}, 'free_thresh'),
    ({'mode': 'ternary'}, 'mode'),
    ({'mode': 3}, 'mode'),
    ({'image': 'missing.pgm'}, 'image'),
    ({'image': 'garbage.pgm'}, 'image'),
    ({'image': 'empty.pgm'}, 'image'),
]


@pytest.mark.parametrize('overrides, field', BAD_KEYS,
                         ids=[f'{f}-{i}' for i, (_, f) in enumerate(BAD_KEYS)])
def test_bad_key_gives_map_error_naming_file_and_field(tmp_path, overrides, field):
    write_pgm(tmp_path / 'map.pgm', ALL_GREYS)
    (tmp_path / 'garbage.pgm').write_bytes(b'P5\n10 10\n255\n\x00\x01')  # truncated data
    (tmp_path / 'empty.pgm').write_bytes(b'')
    path = write_yaml(tmp_path / 'bad.yaml', **overrides)
    with pytest.raises(MapError) as info:
        load_map(path)
    message = str(info.value)
    assert str(path) in message and field in message
    assert '\n' not in message
    assert info.value.__cause__ is None or isinstance(info.value.__cause__, MapError)


@pytest.mark.parametrize('text, hint', [
    ('image: [unclosed\n', 'YAML'),
    ('- just\n- a list\n', 'mapping'),
    ('', 'mapping'),
    ('\timage: map.pgm\n', 'YAML'),
])
def test_malformed_yaml(tmp_path, text, hint):
    path = tmp_path / 'bad.yaml'
    path.write_text(text)
    with pytest.raises(MapError, match=hint) as info:
        load_map(path)
    assert str(path) in str(info.value)


def test_missing_and_unreadable_yaml(tmp_path):
    with pytest.raises(MapError, match='not found') as info:
        load_map(tmp_path / 'nope.yaml')
    assert 'nope.yaml' in str(info.value)
    with pytest.raises(MapError, match='cannot read'):
        load_map(tmp_path)                        # a directory
    (tmp_path / 'bin.yaml').write_bytes(b'\xff\xfe\x00image')
    with pytest.raises(MapError, match='bin.yaml'):
        load_map(tmp_path / 'bin.yaml')


# --- the shared ROS maps -----------------------------------------------------------------

@pytest.mark.parametrize('yaml_name, pgm_name, free_thresh', [
    ('turtlebot3/map.yaml', 'turtlebot3/map.pgm', 0.196),
    ('depot/depot.yaml', 'depot/depot.pgm', 0.25),
])
def test_shared_ros_maps_counts(yaml_name, pgm_name, free_thresh):
    if not ROSMAPS.is_dir():
        pytest.skip(f'shared benchmark maps not found at {ROSMAPS} '
                    f'(only in the project workspace)')
    pixels = read_pgm(ROSMAPS / pgm_name)
    p = (255.0 - pixels.astype(float)) / 255.0
    occupied = int((p >= 0.65).sum())
    free = int((p <= free_thresh).sum())
    unknown = pixels.size - occupied - free
    grid = load_map(ROSMAPS / yaml_name)
    assert grid.data.shape == pixels.shape
    assert (int((grid.data == 0).sum()), int((grid.data == 100).sum()),
            int((grid.data == -1).sum())) == (free, occupied, unknown)
    np.testing.assert_array_equal(grid.data[::-1] == 100, p >= 0.65)
    grey = pixels == 205
    assert grey.any()
    if free_thresh < 50 / 255:
        assert (grid.data[::-1][grey] == -1).all()      # turtlebot3: grey is unknown
    else:
        assert (grid.data[::-1][grey] == 0).all()       # depot: grey is free
    assert math.isclose(grid.resolution, 0.05)
