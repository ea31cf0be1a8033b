"""Robot presets: ``config/preset_<name>.yaml`` (or any YAML file of the same layout) read
into a ``(RobotConfig, DWAConfig)`` pair.
"""
from __future__ import annotations

import ast
from dataclasses import fields
import math
import operator
from pathlib import Path
import sys
from typing import Any

from ..errors import ConfigError
from .dwa import DWAConfig
from .robot import RobotConfig

_OPS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
        ast.Div: operator.truediv, ast.Pow: operator.pow}


def _eval_expr(text: str) -> float:
    """Evaluate a tiny arithmetic expression such as ``2*pi`` or ``pi/24`` (no names but pi)."""
    def ev(node: ast.AST) -> float:
        if isinstance(node, ast.Expression):
            return ev(node.body)
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) \
                and not isinstance(node.value, bool):
            return float(node.value)
        if isinstance(node, ast.Name) and node.id == 'pi':
            return math.pi
        if isinstance(node, ast.BinOp) and type(node.op) in _OPS:
            return _OPS[type(node.op)](ev(node.left), ev(node.right))
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            val = ev(node.operand)
            return -val if isinstance(node.op, ast.USub) else val
        raise ValueError(text)
    return ev(ast.parse(text.strip(), mode='eval'))


def config_dirs() -> list[Path]:
    """Where presets are looked up: the source tree's ``config/``, then the installed share
    directory of an install prefix above this file (colcon: ``install/fusion_nav``), then
    ``sys.prefix/share`` (pip)."""
    here = Path(__file__).resolve()
    dirs = [here.parents[3] / 'config']
    dirs += [p / 'share' / 'fusion_nav' / 'config' for p in here.parents[4:]
             if (p / 'share' / 'fusion_nav' / 'config').is_dir()]
    dirs.append(Path(sys.prefix) / 'share' / 'fusion_nav' / 'config')
    return list(dict.fromkeys(dirs))


def _resolve_preset(name_or_path: str | Path) -> Path:
    text = str(name_or_path)
    looks_like_path = (isinstance(name_or_path, Path) or '/' in text
                       or text.endswith(('.yaml', '.yml')))
    if looks_like_path:
        path = Path(text).expanduser()
        if not path.is_file():
            raise ConfigError(f'preset file {path} does not exist')
        return path
    if not text.replace('_', '').replace('-', '').isalnum():
        raise ConfigError(f'preset name {text!r} is not a plain name')
    tried = []
    for d in config_dirs():
        cand = d / f'preset_{text}.yaml'
        if cand.is_file():
            return cand
        tried.append(str(cand))
    raise ConfigError(f'unknown preset {text!r}; looked for {", ".join(tried)}')


def _section(path: Path, doc: dict, key: str, cls: type) -> Any:
    raw = doc.get(key, {}) or {}
    if not isinstance(raw, dict):
        raise ConfigError(f'{path}: section {key!r} must be a mapping, got {raw!r}')
    allowed = {f.name for f in fields(cls)}
    kwargs: dict[str, Any] = {}
    for field_name, value in raw.items():
        if field_name not in allowed:
            raise ConfigError(f'{path}: unknown field {key}.{field_name} '
                              f'(allowed: {", ".join(sorted(allowed))})')
        if isinstance(value, str) and (any(c.isdigit() for c in value) or 'pi' in value):
            try:
                value = _eval_expr(value)
            except (ValueError, SyntaxError, ZeroDivisionError, OverflowError):
                pass  # left as a string; the dataclass reports it if a number was needed
        kwargs[field_name] = value
    try:
        return cls(**kwargs)
    except ConfigError as exc:
        raise ConfigError(f'{path}: {key}: {exc}') from None
    except TypeError as exc:
        raise ConfigError(f'{path}: {key}: {exc}') from None


def load_preset(name_or_path: str | Path) -> tuple[RobotConfig, DWAConfig]:
    """Read ``preset_<name>.yaml`` (or a YAML path) with sections ``robot:`` and ``dwa:``.

    Numbers may be written as simple expressions of ``pi`` (``2*pi``, ``pi/24``). Unknown
    keys, bad values or a malformed file raise ConfigError naming the file and the field.
    """
    import yaml

    path = _resolve_preset(name_or_path)
    try:
        doc = yaml.safe_load(path.read_text(encoding='utf-8'))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise ConfigError(f'{path}: cannot read preset: {exc}') from None
    if doc is None:
        doc = {}
    if not isinstance(doc, dict):
        raise ConfigError(f'{path}: a preset must be a mapping with robot: and dwa: sections')
    for key in doc:
        if key not in ('robot', 'dwa'):
            raise ConfigError(f'{path}: unknown section {key!r} (allowed: robot, dwa)')
    robot = _section(path, doc, 'robot', RobotConfig)
    dwa = _section(path, doc, 'dwa', DWAConfig)
    return robot, dwa
