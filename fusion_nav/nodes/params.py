"""ROS parameters generated from the core's frozen config dataclasses.

``ConfigParams`` declares one parameter per dataclass field (the field's default, its
``metadata['doc']`` as the description), builds the dataclass from the values given at
start-up, and checks every later ``ros2 param set`` by building the dataclass again: an
invalid value is refused with the dataclass's reason, never silently ignored. Integers are
accepted for float fields (``-p robot_radius:=0``).
"""
from __future__ import annotations

from dataclasses import fields, replace
from typing import Any, Callable

from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter

from fusion_nav.core.errors import ConfigError


def _ros_value(value: Any) -> Any:
    return list(value) if isinstance(value, tuple) else value


def _py_value(default: Any, value: Any) -> Any:
    """A parameter value as the dataclass field of ``default``'s type takes it."""
    if isinstance(default, bool):
        return value
    if isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if isinstance(default, tuple):
        return tuple(value) if value is not None else ()
    return value


class ConfigParams:
    """The parameters of one config dataclass on ``node``, named ``prefix + field``.

    ``value`` is the current validated instance. ``on_change(new)`` is called after an
    accepted ``ros2 param set`` (when given)."""

    def __init__(self, node: Node, cls: type, prefix: str = '',
                 on_change: Callable[[Any], None] | None = None) -> None:
        self.cls, self.prefix, self.on_change = cls, prefix, on_change
        self._fields = {prefix + f.name: f for f in fields(cls)}
        base = cls()
        values = {}
        for pname, f in self._fields.items():
            default = getattr(base, f.name)
            text = f.metadata.get('doc', f'{cls.__name__}.{f.name}')
            desc = ParameterDescriptor(description=text, dynamic_typing=True)
            node.declare_parameter(pname, _ros_value(default), desc)
            values[f.name] = _py_value(default, node.get_parameter(pname).value)
        try:
            self.value = cls(**values)
        except (ConfigError, TypeError) as exc:
            raise ConfigError(f'node {node.get_name()}: {exc}') from None
        node.add_on_set_parameters_callback(self._check)

    def _check(self, params: list[Parameter]) -> SetParametersResult:
        mine = [p for p in params if p.name in self._fields]
        if not mine:
            return SetParametersResult(successful=True)
        changes = {}
        for p in mine:
            f = self._fields[p.name]
            changes[f.name] = _py_value(getattr(self.value, f.name), p.value)
        try:
            new = replace(self.value, **changes)
        except (ConfigError, TypeError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self.value = new
        if self.on_change is not None:
            self.on_change(new)
        return SetParametersResult(successful=True)


class NodeParams:
    """The node's own parameters (not of a core dataclass: topics, frames, rates): name ->
    (default, description, check). ``check(value)`` returns an error text or ''. They are
    read-only after start-up (the node is wired with them), so ``ros2 param set`` is refused
    with that reason."""

    def __init__(self, node: Node, spec: dict[str, tuple]) -> None:
        self.spec = spec
        self.values: dict[str, Any] = {}
        for name, (default, text, *check) in spec.items():
            node.declare_parameter(name, default, ParameterDescriptor(
                description=text, read_only=True, dynamic_typing=isinstance(default, float)))
            value = node.get_parameter(name).value
            if isinstance(default, float) and isinstance(value, int) \
                    and not isinstance(value, bool):
                value = float(value)
            why = check[0](value) if check else ''
            if why:
                raise ConfigError(f'parameter {name}: {why}, got {value!r}')
            self.values[name] = value
        node.add_on_set_parameters_callback(self._check)

    def __getitem__(self, name: str) -> Any:
        return self.values[name]

    def _check(self, params: list[Parameter]) -> SetParametersResult:
        for p in params:
            if p.name not in self.spec:
                continue
            default, _, *check = self.spec[p.name]
            why = check[0](p.value) if check else ''
            if why:
                return SetParametersResult(successful=False,
                                           reason=f'parameter {p.name}: {why}, got {p.value!r}')
        for p in params:
            if p.name in self.spec:
                self.values[p.name] = p.value
        return SetParametersResult(successful=True)


def positive(value: Any) -> str:
    """'' for a finite number > 0, else the reason."""
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and value > 0 \
        and value != float('inf')
    return '' if ok else 'must be a number > 0'


def one_of(*choices: str) -> Callable[[Any], str]:
    def check(value: Any) -> str:
        return '' if value in choices else f'must be one of {", ".join(choices)}'
    return check
