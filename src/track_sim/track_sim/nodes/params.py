"""Declarative ROS parameters: one table per node, declared with descriptions and ranges.

Each node lists its parameters as :class:`Param` rows; :func:`declare` turns them into
``ParameterDescriptor`` s (``FloatingPointRange`` / ``IntegerRange`` where a range is given) so
``ros2 param describe`` shows units and limits and an out-of-range value from a YAML
``--params-file`` is refused by rcl with a message naming the parameter.
:func:`yaml_params` writes a params file in the ``/**: ros__parameters:`` layout.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml


@dataclass(frozen=True)
class Param:
    """One declared parameter: name, default (its type fixes the ROS type), description, range."""

    name: str
    default: Any
    description: str
    range: tuple[float, float] | None = None


def descriptor(p: Param) -> Any:
    """rcl_interfaces/ParameterDescriptor for ``p`` (imported lazily: this module stays rclpy-free)."""
    from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

    d = ParameterDescriptor(name=p.name, description=p.description)
    if p.range is not None:
        lo, hi = p.range
        if isinstance(p.default, bool):
            pass
        elif isinstance(p.default, int):
            d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
        elif isinstance(p.default, float):
            d.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)]
    return d


def declare(node: Any, table: list[Param]) -> dict[str, Any]:
    """Declare every parameter of ``table`` on ``node``; returns {name: value} after overrides."""
    from rclpy.parameter import Parameter

    values: dict[str, Any] = {}
    for p in table:
        default = p.default
        if isinstance(default, list) and not default:
            # an empty list has no ROS type: declare it as a string array
            param = node.declare_parameter(p.name, Parameter.Type.STRING_ARRAY, descriptor(p))
            value = param.value
            values[p.name] = list(value) if value is not None else []
            continue
        param = node.declare_parameter(p.name, default, descriptor(p))
        value = param.value
        values[p.name] = list(value) if isinstance(value, (list, tuple)) or hasattr(value, "tolist") else value
    return values


def help_epilog(table: list[Param]) -> str:
    """``--help`` text listing the ROS parameters (use with argparse.RawDescriptionHelpFormatter)."""
    lines = ["ROS parameters (--ros-args -p NAME:=VALUE, or --ros-args --params-file FILE.yaml):"]
    for p in table:
        rng = "" if p.range is None or isinstance(p.default, bool) else f", range {p.range[0]:g}..{p.range[1]:g}"
        lines.append(f"  {p.name} (default {p.default!r}{rng})")
        lines.append(f"      {p.description}")
    return "\n".join(lines)


def node_argv(argv: list[str] | None, description: str, table: list[Param]) -> list[str]:
    """Full argv of a node's ``main``: answers ``--help`` (with the ROS parameter table) and returns
    ``[prog, *args]`` for ``rclpy.init``; ``--ros-args`` sections are left to rclpy."""
    import argparse
    import sys

    from rclpy.utilities import remove_ros_args

    full = list(sys.argv if argv is None else [sys.argv[0], *argv])
    parser = argparse.ArgumentParser(
        description=description, epilog=help_epilog(table), formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.parse_args(remove_ros_args(full)[1:])
    return full


def defaults(table: list[Param]) -> dict[str, Any]:
    """{name: default} of a table."""
    return {p.name: p.default for p in table}


def yaml_params(path: Path | str, node_name: str, values: dict[str, Any]) -> Path:
    """Write a ROS 2 params file (``node_name: ros__parameters: ...``) and return its path."""
    path = Path(path)
    path.write_text(yaml.safe_dump({node_name: {"ros__parameters": values}}, sort_keys=True))
    return path
