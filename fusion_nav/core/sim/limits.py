"""Scenario limits the command lines check while parsing (nothing heavy imported)."""
from __future__ import annotations

MAX_ROBOTS = 16          # robots in one simulated world
MAX_OBSTACLES = 50       # random boxes per scenario
MAX_MOVING = 20          # random moving discs per scenario
