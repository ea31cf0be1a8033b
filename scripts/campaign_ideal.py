#!/usr/bin/env python3
"""The ideal robot in a campaign's scenarios (see fusion_nav.campaign_ideal).

    python scripts/campaign.py --mode sim --runs 60 --moving 2 4 --obstacles 0 --baseline \
        --json out/moving.json
    python scripts/campaign_ideal.py out/moving.json --margin 0.05
"""
from pathlib import Path
import sys

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fusion_nav.campaign_ideal import PROG, main  # noqa: E402
from fusion_nav.cli.args import run_main  # noqa: E402

if __name__ == '__main__':
    sys.exit(run_main(PROG, main))
