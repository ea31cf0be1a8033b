"""map_io against references written here: the map_server pixel rules applied pixel by pixel,
hand-made P5/PNG/TIFF images, a P5 + YAML reader for what save_map writes, the atomic write."""
from __future__ import annotations

import contextlib
import locale
import os
from pathlib import Path
import stat

import numpy as np
from PIL import Image
import pytest
from test_map_io import read_pgm, write_pgm
import yaml

from fusion_nav.core import GridMap, MapError, load_map, save_map
from fusion_nav.core.maps import map_io
from fusion_nav.core.maps.map_io import MapFile, read_map, read_text, to_trinary

SHARED = Path(__file__).resolve().parents[1].parent / 'shared'
ROSMAPS = SHARED / 'benchmarks' / 'rosmaps'


# --- references ---------------------------------------------------------------------------

def ref_value(v: float, alpha: float | None, mode: str, negate: bool, occ: float,
              free: float) -> int:
    """One pixel as map_server publishes it (inclusive thresholds, as the project specifies)."""
    if mode == 'raw':
        r = round(v)
        return r if r <= 100 else -1
    if mode == 'trinary' and alpha is not None:
        v = (3 * v + alpha) / 4
    p = v / 255 if negate else (255 - v) / 255
    if mode == 'scale' and alpha is not None and alpha < 255:
        return -1
    if p >= occ:
        return 100
    if p <= free:
        return 0
    if mode == 'trinary':
        return -1
    return int(round((p - free) / (occ - free) * 100))


def ref_map(shade, alpha, mode='trinary', negate=False, occ=0.65, free=0.196) -> np.ndarray:
    """The values in OccupancyGrid order: image row 0 (top) is the last row."""
    shade = np.asarray(shade, float)
    out = np.empty(shade.shape, np.int8)
    for (r, c), v in np.ndenumerate(shade):
        out[r, c] = ref_value(v, None if alpha is None else float(alpha[r, c]), mode, negate,
                              occ, free)
    return out[::-1]


def ref_trinary(values: np.ndarray, mode: str, occ: float, free: float) -> np.ndarray:
    out = np.full(values.shape, -1, np.int8)
    for idx, v in np.ndenumerate(values):
        if v in (0, 100):
            out[idx] = v
        elif mode == 'raw' and 1 <= v <= 99:
            out[idx] = 100 if v / 100 >= occ else 0 if v / 100 <= free else -1
    return out


BASE = {'image': 'map.pgm', 'resolution': 0.05, 'origin': '[-1.0, 2.0, 0.0]', 'negate': 0,
        'occupied_thresh': 0.65, 'free_thresh': 0.196}


def write_yaml(path: Path, **overrides) -> Path:
    keys = dict(BASE, **overrides)
    path.write_text(''.join(f'{k}: {v}\n' for k, v in keys.items() if v is not None))
    return path


GREYS = np.arange(256, dtype=np.uint8).reshape(16, 16)


@contextlib.contextmanager
def c_locale():
    """LC_CTYPE 'C': a locale whose default text encoding is ASCII."""
    old = locale.setlocale(locale.LC_CTYPE)
    locale.setlocale(locale.LC_CTYPE, 'C')
    try:
        yield
    finally:
        locale.setlocale(locale.LC_CTYPE, old)


# --- pixel rules ----------------------------------------------------------------------------

@pytest.mark.parametrize('mode', ['trinary', 'scale', 'raw'])
@pytest.mark.parametrize('negate', [False, True])
@pytest.mark.parametrize('occ, free', [(0.65, 0.196), (0.6, 0.2), (0.9, 0.1)])
def test_every_grey_every_mode(tmp_path, mode, negate, occ, free):
    write_pgm(tmp_path / 'map.pgm', GREYS)
    path = write_yaml(tmp_path / 'm.yaml', mode=mode, negate=str(negate).lower(),
                      occupied_thresh=occ, free_thresh=free)
    got = read_map(path)
    expected = ref_map(GREYS, None, mode, negate, occ, free)
    assert got.values.dtype == np.int8 and got.values.flags['C_CONTIGUOUS']
    np.testing.assert_array_equal(got.values, expected)
    assert (got.mode, got.negate, got.occupied_thresh, got.free_thresh) == (
        mode, negate, occ, free)
    assert got.resolution == 0.05 and got.origin == (-1.0, 2.0, 0.0)
    assert got.yaml_path == str(path) and got.image_path == str(tmp_path / 'map.pgm')
    grid = load_map(path)
    np.testing.assert_array_equal(grid.data, ref_trinary(expected, mode, occ, free))
    assert grid.source == str(path)
    assert grid.resolution == 0.05 and grid.origin == (-1.0, 2.0, 0.0)


def test_mode_defaults_to_trinary(tmp_path):
    write_pgm(tmp_path / 'map.pgm', GREYS)
    got = read_map(write_yaml(tmp_path / 'm.yaml'))
    assert got.mode == 'trinary'
    np.testing.assert_array_equal(got.values, ref_map(GREYS, None))


def test_scale_threshold_boundaries_and_rounding(tmp_path):
    # p = 1 - v/255 hits occ = 0.6 at v = 102 and free = 0.2 at v = 204
    pixels = np.array([[101, 102, 103, 150, 203, 204, 205]], np.uint8)
    write_pgm(tmp_path / 'map.pgm', pixels)
    got = read_map(write_yaml(tmp_path / 'm.yaml', mode='scale', occupied_thresh=0.6,
                              free_thresh=0.2))
    assert got.values[0, :2].tolist() == [100, 100]
    assert got.values[0, -2:].tolist() == [0, 0]
    np.testing.assert_array_equal(got.values, ref_map(pixels, None, 'scale', occ=0.6, free=0.2))


@pytest.mark.parametrize('mode', ['trinary', 'scale', 'raw'])
def test_alpha_la_and_rgba(tmp_path, mode):
    rng = np.random.default_rng(7)
    lum = rng.integers(0, 256, (6, 9)).astype(np.uint8)
    alpha = rng.choice(np.array([0, 1, 128, 254, 255], np.uint8), lum.shape)
    Image.fromarray(np.stack([lum, alpha], -1), 'LA').save(tmp_path / 'la.png')
    rgb = rng.integers(0, 256, (6, 9, 3)).astype(np.uint8)
    Image.fromarray(np.dstack([rgb, alpha]), 'RGBA').save(tmp_path / 'rgba.png')
    for image, shade in (('la.png', lum), ('rgba.png', rgb.astype(float).mean(-1))):
        path = write_yaml(tmp_path / 'm.yaml', image=image, mode=mode, free_thresh=0.25)
        expected = ref_map(shade, alpha, mode, free=0.25)
        np.testing.assert_array_equal(read_map(path).values, expected, err_msg=image)


def test_raw_rounds_the_channel_mean(tmp_path):
    rgb = np.array([[[100, 100, 101], [100, 101, 101], [0, 0, 1], [0, 1, 1], [99, 100, 101]]],
                   np.uint8)
    Image.fromarray(rgb).save(tmp_path / 'c.png')
    got = read_map(write_yaml(tmp_path / 'm.yaml', image='c.png', mode='raw'))
    assert got.values.tolist() == [[100, -1, 0, 1, 100]]


@pytest.mark.parametrize('suffix', ['png', 'tif'])
def test_16_bit_grey_scaled_to_8_bit(tmp_path, suffix):
    v16 = np.array([[0, 257, 1000, 25700, 25957, 32768, 52428, 65535]], np.uint16)
    Image.fromarray(v16).save(tmp_path / f'g.{suffix}')
    shade = v16.astype(float) * 255 / 65535
    for mode in ('trinary', 'scale', 'raw'):
        path = write_yaml(tmp_path / 'm.yaml', image=f'g.{suffix}', mode=mode)
        np.testing.assert_array_equal(read_map(path).values, ref_map(shade, None, mode))


def test_32_bit_grey_clipped_to_16_bit_range(tmp_path):
    v = np.array([[-70000, -5, 0, 25700, 70000, 65535]], np.int32)
    Image.fromarray(v).save(tmp_path / 'i.tif')
    assert Image.open(tmp_path / 'i.tif').mode == 'I'
    shade = np.clip(v, 0, 65535) * 255 / 65535
    for mode in ('trinary', 'raw'):
        path = write_yaml(tmp_path / 'm.yaml', image='i.tif', mode=mode)
        np.testing.assert_array_equal(read_map(path).values, ref_map(shade, None, mode))


def test_bilevel_png(tmp_path):
    bits = np.array([[True, False, True], [False, False, True]])
    Image.fromarray(bits).save(tmp_path / 'b.png')
    assert Image.open(tmp_path / 'b.png').mode == '1'
    got = read_map(write_yaml(tmp_path / 'm.yaml', image='b.png'))
    np.testing.assert_array_equal(got.values, ref_map(bits * 255.0, None))


def test_palette_png_with_and_without_transparency(tmp_path):
    palette = [0, 0, 0, 255, 255, 255, 255, 0, 0, 128, 128, 128]
    index = np.array([[0, 1, 2, 3], [3, 2, 1, 0]], np.uint8)
    colours = np.array(palette, float).reshape(-1, 3)
    img = Image.fromarray(index, 'P')
    img.putpalette(palette)
    img.save(tmp_path / 'p.png')
    img.save(tmp_path / 't.png', transparency=1)
    shade = colours[index].mean(-1)
    alpha = np.where(index == 1, 0, 255)
    for mode in ('trinary', 'scale'):
        got = read_map(write_yaml(tmp_path / 'm.yaml', image='p.png', mode=mode))
        np.testing.assert_array_equal(got.values, ref_map(shade, None, mode))
        got = read_map(write_yaml(tmp_path / 'm.yaml', image='t.png', mode=mode))
        np.testing.assert_array_equal(got.values, ref_map(shade, alpha, mode))


def test_palette_with_alpha_pa(tmp_path):
    palette = [0, 0, 0, 255, 255, 255, 200, 100, 0]
    index = np.array([[0, 1, 2], [2, 1, 0]], np.uint8)
    alpha = np.array([[255, 0, 128], [255, 255, 10]], np.uint8)
    img = Image.fromarray(index, 'P')
    img.putpalette(palette)
    pa = img.convert('PA')
    pa.putalpha(Image.fromarray(alpha, 'L'))
    assert pa.mode == 'PA'
    tif = tmp_path / 'pa.tif'
    pa.save(tif)
    if Image.open(tif).mode != 'PA':
        pytest.skip('this Pillow does not keep PA images in TIFF')
    shade = np.array(palette, float).reshape(-1, 3)[index].mean(-1)
    for mode in ('trinary', 'scale'):
        got = read_map(write_yaml(tmp_path / 'm.yaml', image='pa.tif', mode=mode))
        np.testing.assert_array_equal(got.values, ref_map(shade, alpha, mode))


def test_cmyk_and_float_images_via_rgb(tmp_path):
    img = Image.new('CMYK', (3, 1))
    for x, k in enumerate((0, 255, 100)):
        img.putpixel((x, 0), (0, 0, 0, k))
    img.save(tmp_path / 'c.tif')
    got = read_map(write_yaml(tmp_path / 'm.yaml', image='c.tif'))
    np.testing.assert_array_equal(got.values, ref_map([[255, 0, 155]], None))
    f = np.array([[0.0, 250.4, 300.0, -3.0, 120.0]], np.float32)
    Image.fromarray(f).save(tmp_path / 'f.tif')
    got = read_map(write_yaml(tmp_path / 'm.yaml', image='f.tif', mode='raw'))
    np.testing.assert_array_equal(got.values, ref_map([[0, 250, 255, 0, 120]], None, 'raw'))


def test_rows_flipped_and_columns_kept(tmp_path):
    pixels = np.full((3, 4), 254, np.uint8)
    pixels[0, 3] = 0
    pixels[2, 0] = 0
    write_pgm(tmp_path / 'map.pgm', pixels)
    values = read_map(write_yaml(tmp_path / 'm.yaml')).values
    assert values.shape == (3, 4)
    assert sorted(zip(*np.nonzero(values == 100))) == [(0, 0), (2, 3)]


# --- to_trinary on MapFile values ---------------------------------------------------------

@pytest.mark.parametrize('mode, occ, free', [('raw', 0.65, 0.25), ('raw', 0.5, 0.3),
                                             ('scale', 0.65, 0.25), ('trinary', 0.65, 0.25)])
def test_to_trinary(mode, occ, free):
    values = np.array([[-1, 0, 1, 24, 25, 26, 29, 30, 31, 49, 50, 51, 64, 65, 66, 99, 100]],
                      np.int8)
    mf = MapFile(values, 0.1, (0.0, 0.0, 0.0), mode, False, occ, free, 'y', 'i')
    out = to_trinary(mf)
    assert out.dtype == np.int8
    np.testing.assert_array_equal(out, ref_trinary(values, mode, occ, free))


# --- YAML metadata ----------------------------------------------------------------------

def test_numbers_as_yaml_1_2_strings_and_ints(tmp_path):
    write_pgm(tmp_path / 'map.pgm', GREYS)
    got = read_map(write_yaml(tmp_path / 'm.yaml', resolution='5e-2',
                              origin='[+1E+1, -.5e1, 1]', occupied_thresh='"  6.5e-1 "',
                              free_thresh='2.e-1'))
    assert got.resolution == 0.05 and got.origin == (10.0, -5.0, 1.0)
    assert isinstance(got.origin[2], float)
    assert got.occupied_thresh == 0.65 and got.free_thresh == 0.2
    got = read_map(write_yaml(tmp_path / 'm.yaml', resolution=1, negate='true'))
    assert got.resolution == 1.0 and isinstance(got.resolution, float) and got.negate is True
    assert read_map(write_yaml(tmp_path / 'm.yaml', negate=1)).negate is True
    assert read_map(write_yaml(tmp_path / 'm.yaml', negate=0)).negate is False
    assert read_map(write_yaml(tmp_path / 'm.yaml', negate='false')).negate is False


@pytest.mark.parametrize('key, value', [
    ('resolution', 1e-4), ('resolution', 1e3), ('occupied_thresh', 1.0), ('free_thresh', 0.0),
    ('origin', '[1.0e7, -1.0e7, 100.0]'), ('origin', '[-1.0e7, 1.0e7, -7.0]'),
])
def test_limits_are_accepted(tmp_path, key, value):
    write_pgm(tmp_path / 'map.pgm', GREYS)
    got = read_map(write_yaml(tmp_path / 'm.yaml', **{key: value}))
    if key == 'origin':
        assert got.origin == tuple(float(v) for v in value.strip('[]').split(','))
    else:
        assert getattr(got, key) == value


@pytest.mark.parametrize('overrides, message', [
    ({'image': None}, 'image: missing key'),
    ({'image': "'  '"}, "image: must be a non-empty file name, got '  '"),
    ({'image': '3'}, 'image: must be a non-empty file name, got 3'),
    ({'resolution': None}, 'resolution: missing key'),
    ({'resolution': 9.9e-5}, 'resolution: must be 0.0001 to 1000 [m/cell], got 9.9e-05'),
    ({'resolution': 1000.5}, 'resolution: must be 0.0001 to 1000 [m/cell], got 1000.5'),
    ({'resolution': '"5e-2x"'}, "resolution: must be a number, got '5e-2x'"),
    ({'resolution': '"x5e-2"'}, "resolution: must be a number, got 'x5e-2'"),
    ({'resolution': '"5e"'}, "resolution: must be a number, got '5e'"),
    ({'resolution': '"e5"'}, "resolution: must be a number, got 'e5'"),
    ({'resolution': '"."'}, "resolution: must be a number, got '.'"),
    ({'resolution': '"inf"'}, "resolution: must be a number, got 'inf'"),
    ({'resolution': 'true'}, 'resolution: must be a number, got True'),
    ({'resolution': '[1]'}, 'resolution: must be a number, got [1]'),
    ({'resolution': '.inf'}, 'resolution: must be finite, got inf'),
    ({'resolution': '-.inf'}, 'resolution: must be finite, got -inf'),
    ({'resolution': '.nan'}, 'resolution: must be finite, got nan'),
    ({'origin': None}, 'origin: missing key'),
    ({'origin': '[1, 2]'}, 'origin: must be a list [x, y, yaw] of 3 numbers, got [1, 2]'),
    ({'origin': '[1, 2, 3, 4]'},
     'origin: must be a list [x, y, yaw] of 3 numbers, got [1, 2, 3, 4]'),
    ({'origin': '"1 2 3"'}, "origin: must be a list [x, y, yaw] of 3 numbers, got '1 2 3'"),
    ({'origin': '[0, x, 0]'}, "origin: must be a number, got 'x'"),
    ({'origin': '[0, 0, .nan]'}, 'origin: must be finite, got nan'),
    ({'origin': '[10000000.5, 0, 0]'},
     'origin: x and y must be within +-1e+07 m, got (10000000.5, 0.0, 0.0)'),
    ({'origin': '[0, -10000000.5, 0]'},
     'origin: x and y must be within +-1e+07 m, got (0.0, -10000000.5, 0.0)'),
    ({'negate': None}, 'negate: missing key'),
    ({'negate': 2}, 'negate: must be 0, 1, true or false, got 2'),
    ({'negate': -1}, 'negate: must be 0, 1, true or false, got -1'),
    ({'negate': 1.0}, 'negate: must be 0, 1, true or false, got 1.0'),
    ({'negate': '"1"'}, "negate: must be 0, 1, true or false, got '1'"),
    ({'occupied_thresh': None}, 'occupied_thresh: missing key'),
    ({'occupied_thresh': 1.01}, 'occupied_thresh: must lie in [0, 1], got 1.01'),
    ({'occupied_thresh': -0.5, 'free_thresh': -0.6},
     'occupied_thresh: must lie in [0, 1], got -0.5'),
    ({'free_thresh': None}, 'free_thresh: missing key'),
    ({'free_thresh': -0.01}, 'free_thresh: must lie in [0, 1], got -0.01'),
    ({'free_thresh': 1.5, 'occupied_thresh': 1.0}, 'free_thresh: must lie in [0, 1], got 1.5'),
    ({'free_thresh': 0.65}, 'free_thresh: must be smaller than occupied_thresh (0.65 >= 0.65)'),
    ({'free_thresh': 0.7}, 'free_thresh: must be smaller than occupied_thresh (0.7 >= 0.65)'),
    ({'mode': 'Trinary'}, "mode: must be one of trinary, scale, raw, got 'Trinary'"),
    ({'mode': 'null'}, 'mode: must be one of trinary, scale, raw, got None'),
])
def test_bad_metadata_messages(tmp_path, overrides, message):
    write_pgm(tmp_path / 'map.pgm', GREYS)
    path = write_yaml(tmp_path / 'bad.yaml', **overrides)
    with pytest.raises(MapError) as info:
        read_map(path)
    assert str(info.value) == f'{path}: {message}'
    assert info.value.__cause__ is None and info.value.__context__ is None


def test_image_with_home_directory(tmp_path, monkeypatch):
    home = tmp_path / 'home'
    home.mkdir()
    write_pgm(home / 'h.pgm', GREYS)
    monkeypatch.setenv('HOME', str(home))
    sub = tmp_path / 'maps'
    sub.mkdir()
    got = read_map(write_yaml(sub / 'm.yaml', image='~/h.pgm'))
    assert got.image_path == str(home / 'h.pgm')
    np.testing.assert_array_equal(got.values, ref_map(GREYS, None))


def test_relative_image_is_relative_to_the_yaml(tmp_path, monkeypatch):
    sub = tmp_path / 'a' / 'b'
    sub.mkdir(parents=True)
    write_pgm(sub / 'map.pgm', GREYS)
    write_yaml(sub / 'm.yaml')
    monkeypatch.chdir(tmp_path)
    got = read_map(Path('a/b/m.yaml'))
    assert got.image_path == str(Path('a/b/map.pgm'))
    assert got.yaml_path == str(Path('a/b/m.yaml'))
    got = read_map(write_yaml(tmp_path / 'abs.yaml', image=str(sub / 'map.pgm')))
    assert got.image_path == str(sub / 'map.pgm')


# --- bad YAML and files -----------------------------------------------------------------

@pytest.mark.parametrize('text, tail', [
    ('\timage: map.pgm\n',
     " at line 1, column 1: found character '\\t' that cannot start any token"),
    ('image: map.pgm\n  resolution: 0.05\n',
     ' at line 2, column 13: mapping values are not allowed here'),
    ('a: 1\nb\x07: 2\n', ': unacceptable character #x0007: special characters are not allowed'),
])
def test_yaml_syntax_error_message(tmp_path, text, tail):
    path = tmp_path / 'bad.yaml'
    path.write_text(text)
    with pytest.raises(MapError) as info:
        read_map(path)
    assert str(info.value) == f'{path}: not valid YAML{tail}'
    assert info.value.__cause__ is None and info.value.__suppress_context__


@pytest.mark.parametrize('text, kind', [('- a\n', 'list'), ('', 'NoneType'), ('3\n', 'int')])
def test_yaml_not_a_mapping(tmp_path, text, kind):
    path = tmp_path / 'bad.yaml'
    path.write_text(text)
    with pytest.raises(MapError) as info:
        read_map(path)
    assert str(info.value) == f'{path}: the map YAML must be a mapping of keys, got {kind}'


def test_read_text_messages(tmp_path):
    with pytest.raises(MapError) as info:
        read_map(tmp_path / 'nope.yaml')
    assert str(info.value) == f'{tmp_path / "nope.yaml"}: map file not found'
    assert info.value.__cause__ is None and info.value.__suppress_context__
    with pytest.raises(MapError, match=r'^' + str(tmp_path) + r': cannot read the map file \('):
        read_map(tmp_path)
    (tmp_path / 'bin.yaml').write_bytes(b'image: \xff\xfe\n')
    with pytest.raises(MapError) as info:
        read_map(tmp_path / 'bin.yaml')
    assert str(info.value).startswith(f'{tmp_path / "bin.yaml"}: cannot read the map file (')
    assert "'utf-8' codec" in str(info.value)
    assert info.value.__cause__ is None and info.value.__suppress_context__
    with pytest.raises(MapError) as info:
        read_text(tmp_path / 'x.txt', what='thing')
    assert str(info.value) == f'{tmp_path / "x.txt"}: thing not found'
    (tmp_path / 'l1.txt').write_bytes('caf\xe9'.encode('latin-1'))
    assert read_text(tmp_path / 'l1.txt', encoding='latin-1') == 'caf\xe9'
    with pytest.raises(MapError, match="cannot read the thing .*'utf-8' codec"):
        read_text(tmp_path / 'l1.txt', what='thing')


def test_utf8_yaml_whatever_the_locale(tmp_path):
    write_pgm(tmp_path / 'map.pgm', GREYS)
    path = tmp_path / 'm.yaml'
    path.write_bytes(('# caf\u00e9 \u2192 map\n' + ''.join(
        f'{k}: {v}\n' for k, v in BASE.items())).encode('utf-8'))
    with c_locale():
        got = read_map(path)
    assert got.resolution == 0.05


def test_image_errors(tmp_path):
    (tmp_path / 'garbage.pgm').write_bytes(b'P5\n10 10\n255\n\x00\x01')
    path = write_yaml(tmp_path / 'm.yaml', image='missing.pgm')
    with pytest.raises(MapError) as info:
        read_map(path)
    assert str(info.value) == f'{path}: image: image file {tmp_path / "missing.pgm"} not found'
    assert info.value.__cause__ is None and info.value.__suppress_context__
    path = write_yaml(tmp_path / 'm.yaml', image='garbage.pgm')
    with pytest.raises(MapError) as info:
        read_map(path)
    assert str(info.value).startswith(
        f'{path}: image: cannot read image {tmp_path / "garbage.pgm"} (')
    assert info.value.__cause__ is None and info.value.__suppress_context__
    (tmp_path / 'text.pgm').write_text('hello')
    with pytest.raises(MapError, match='image: cannot read image .*text.pgm'):
        read_map(write_yaml(tmp_path / 'm.yaml', image='text.pgm'))
    (tmp_path / 'dir.pgm').mkdir()
    with pytest.raises(MapError, match='image: cannot read image .*dir.pgm'):
        read_map(write_yaml(tmp_path / 'm.yaml', image='dir.pgm'))


def test_decompression_bomb_is_a_map_error(tmp_path, monkeypatch):
    write_pgm(tmp_path / 'map.pgm', np.zeros((40, 40)))
    monkeypatch.setattr(Image, 'MAX_IMAGE_PIXELS', 100)
    path = write_yaml(tmp_path / 'm.yaml')
    with pytest.raises(MapError, match=r'image: cannot read image .*map\.pgm \(.*decompression'):
        read_map(path)


# --- save_map, read back with the references above ------------------------------------------

def saved_yaml(path: Path) -> dict:
    return yaml.safe_load(path.read_text(encoding='utf-8'))


def test_save_map_files(tmp_path):
    rng = np.random.default_rng(5)
    data = rng.choice(np.array([0, 100, -1], np.int8), size=(7, 11))
    grid = GridMap(data, 0.025, (1.5, -2.25, 0.125))
    image = save_map(grid, tmp_path / 'out.yaml')
    assert image == tmp_path / 'out.pgm'
    np.testing.assert_array_equal(read_pgm(image),
                                  np.select([data == 0, data == 100], [254, 0], 205)[::-1])
    text = (tmp_path / 'out.yaml').read_text(encoding='utf-8')
    doc = yaml.safe_load(text)
    assert list(doc) == ['image', 'mode', 'resolution', 'origin', 'negate', 'occupied_thresh',
                         'free_thresh']
    assert doc == {'image': 'out.pgm', 'mode': 'trinary', 'resolution': 0.025,
                   'origin': [1.5, -2.25, 0.125], 'negate': 0, 'occupied_thresh': 0.65,
                   'free_thresh': 0.196}
    assert text.startswith('image: out.pgm\n')
    assert 'origin: [1.5, -2.25, 0.125]\n' in text             # map_saver's flow list
    for path in (image, tmp_path / 'out.yaml'):
        assert stat.S_IMODE(path.stat().st_mode) == 0o644
    assert sorted(p.name for p in tmp_path.iterdir()) == ['out.pgm', 'out.yaml']


def test_save_map_image_name_relative_and_absolute(tmp_path):
    data = np.array([[0, 100], [-1, 0]], np.int8)
    grid = GridMap(data, 0.5)
    image = save_map(grid, tmp_path / 'm.yaml', image_name='img.pgm')
    assert image == tmp_path / 'img.pgm'
    assert saved_yaml(tmp_path / 'm.yaml')['image'] == 'img.pgm'
    assert not (tmp_path / 'm.pgm').exists()
    other = tmp_path / 'elsewhere'
    other.mkdir()
    target = other / 'abs.pgm'
    image = save_map(grid, tmp_path / 'a.yaml', image_name=str(target))
    assert image == target
    assert saved_yaml(tmp_path / 'a.yaml')['image'] == str(target)
    np.testing.assert_array_equal(read_pgm(target), [[205, 254], [254, 0]])
    assert not (tmp_path / 'abs.pgm').exists() and not (tmp_path / 'a.pgm').exists()


@pytest.mark.parametrize('comment, head', [
    (None, ''), ('', ''), ('one', '# one\n'), ('a\n\nb', '# a\n#\n# b\n'),
    ('caf\u00e9', '# caf\u00e9\n'),
])
def test_save_map_comment_header(tmp_path, comment, head):
    grid = GridMap(np.zeros((1, 1), np.int8), 1.0)
    with c_locale():
        save_map(grid, tmp_path / 'm.yaml', comment=comment)
    raw = (tmp_path / 'm.yaml').read_bytes()
    assert raw.startswith((head + 'image: m.pgm\n').encode('utf-8'))


def test_save_map_write_errors(tmp_path):
    grid = GridMap(np.zeros((2, 2), np.int8), 1.0)
    path = tmp_path / 'none' / 'm.yaml'
    with pytest.raises(MapError, match=r'^' + str(path) + r': cannot write the map \('):
        save_map(grid, path)
    with pytest.raises(MapError, match='cannot write the map .*null'):
        save_map(grid, tmp_path / 'm.yaml', image_name='a\x00.pgm')
    assert list(tmp_path.iterdir()) == [tmp_path / 'none'] or not any(
        p.is_file() for p in tmp_path.iterdir())


def test_failed_save_keeps_the_old_files(tmp_path, monkeypatch):
    old = GridMap(np.full((3, 3), 100, np.int8), 1.0)
    save_map(old, tmp_path / 'm.yaml')
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    new = GridMap(np.zeros((5, 4), np.int8), 0.5)

    def broken_save(self, fp, format=None, **kwargs):
        Path(fp).write_bytes(b'P5\n4 5\n255\n\x00')
        raise OSError('disk full')

    monkeypatch.setattr(Image.Image, 'save', broken_save)
    with pytest.raises(MapError, match=r'm\.yaml: cannot write the map \(disk full\)') as info:
        save_map(new, tmp_path / 'm.yaml')
    assert info.value.__cause__ is None and info.value.__suppress_context__
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before


def test_atomic_write_temp_file_and_cleanup(tmp_path):
    target = tmp_path / 'x.dat'
    target.write_bytes(b'old')
    seen = []

    def good(tmp):
        seen.append(Path(tmp))
        Path(tmp).write_bytes(b'new')

    map_io._atomic_write(target, good)
    assert target.read_bytes() == b'new'
    assert seen[0].parent == tmp_path and seen[0].name.startswith('.x.dat.')
    assert stat.S_IMODE(target.stat().st_mode) == 0o644
    assert [p.name for p in tmp_path.iterdir()] == ['x.dat']

    def fails_mid_way(tmp):
        Path(tmp).write_bytes(b'ne')
        raise RuntimeError('mid-way')

    with pytest.raises(RuntimeError, match='mid-way'):
        map_io._atomic_write(target, fails_mid_way)
    assert target.read_bytes() == b'new'
    assert [p.name for p in tmp_path.iterdir()] == ['x.dat']

    def removes_then_fails(tmp):
        os.remove(tmp)
        raise ValueError('gone')

    with pytest.raises(ValueError, match='gone'):
        map_io._atomic_write(target, removes_then_fails)
    assert [p.name for p in tmp_path.iterdir()] == ['x.dat']


# --- a shared ROS map ---------------------------------------------------------------------

def test_shared_turtlebot3_map_against_reference():
    if not ROSMAPS.is_dir():
        pytest.skip(f'shared benchmark maps not found at {ROSMAPS} '
                    f'(only in the project workspace)')
    doc = yaml.safe_load((ROSMAPS / 'turtlebot3' / 'map.yaml').read_text())
    pixels = read_pgm(ROSMAPS / 'turtlebot3' / doc['image'])
    p = (255.0 - pixels) / 255.0
    expected = np.where(p >= doc['occupied_thresh'], 100,
                        np.where(p <= doc['free_thresh'], 0, -1))[::-1]
    got = read_map(ROSMAPS / 'turtlebot3' / 'map.yaml')
    np.testing.assert_array_equal(got.values, expected)
    assert got.origin == tuple(float(v) for v in doc['origin'])


def write_16_bit(path: Path, v: np.ndarray, kind: str) -> None:
    if kind == 'pgm':
        h, w = v.shape
        path.write_bytes(b'P5\n%d %d\n65535\n' % (w, h) + v.astype('>u2').tobytes())
    elif kind == 'tif-be':
        h, w = v.shape
        Image.frombytes('I;16B', (w, h), v.astype('>u2').tobytes()).save(path)
    else:
        Image.fromarray(v.astype(np.uint16)).save(path)


@pytest.mark.parametrize('kind, name', [('pgm', 'g.pgm'), ('tif-be', 'g.tif'), ('png', 'g.png')])
def test_16_bit_probability_is_v_over_65535(tmp_path, kind, name):
    v = np.array([[0, 1, 1000, 30000, 52428, 65534, 65535]])
    write_16_bit(tmp_path / name, v, kind)
    cases = [(1.0, 0.0, False), (1.0, 0.0, True)]
    for target in (1000, 30000, 52428):
        p = 1 - target / 65535
        cases += [(p + 1e-7, 0.0, False), (p - 1e-7, 0.0, False),
                  (1.0, 1 - p + 1e-7, True), (1.0, 1 - p - 1e-7, True)]
    for occ, free, negate in cases:
        path = write_yaml(tmp_path / 'm.yaml', image=name, occupied_thresh=repr(occ),
                          free_thresh=repr(free), negate=int(negate))
        prob = v / 65535 if negate else 1 - v / 65535
        expected = np.where(prob >= occ, 100, np.where(prob <= free, 0, -1))[::-1]
        np.testing.assert_array_equal(read_map(path).values, expected,
                                      err_msg=f'{occ!r} {free!r} {negate}')


@pytest.mark.parametrize('shape', [(1, 1), (5, 1), (1, 5)])
def test_single_row_and_column_images(tmp_path, shape):
    pixels = np.resize(np.array([0, 254, 205, 100, 255], np.uint8), shape)
    write_pgm(tmp_path / 'map.pgm', pixels)
    got = read_map(write_yaml(tmp_path / 'm.yaml'))
    np.testing.assert_array_equal(got.values, ref_map(pixels, None))
