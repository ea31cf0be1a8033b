"""The ROS-free command line: ``python -m fusion_nav {plan,sim} ...``.

Each sub-command is a module here with ``register(subparsers)``, which adds its parser and
sets ``func`` to a callable ``func(args) -> int`` (the exit status).
"""
