"""``python -m fusion_nav``: the ROS-free command line."""
from __future__ import annotations

import argparse
import importlib
import importlib.util
import sys

from fusion_nav.cli.args import StrictParser, run_main

SUBCOMMANDS = ('plan', 'sim')


def build_parser() -> argparse.ArgumentParser:
    parser = StrictParser(prog='python -m fusion_nav',
                          description='Adaptive A* + improved DWA navigation, without ROS.')
    sub = parser.add_subparsers(dest='command', required=True,
                                metavar='{' + ','.join(SUBCOMMANDS) + '}')
    for name in SUBCOMMANDS:
        module_name = f'fusion_nav.cli.{name}'
        if importlib.util.find_spec(module_name) is not None:
            importlib.import_module(module_name).register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return run_main(f'fusion_nav {args.command}', lambda: args.func(args))


if __name__ == '__main__':
    sys.exit(main())
