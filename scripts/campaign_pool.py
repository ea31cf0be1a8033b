#!/usr/bin/env python3
"""Several campaign JSON files as one campaign (see fusion_nav.campaign_pool).

    python scripts/campaign.py --mode sim --runs 70 --moving 2 4 --obstacles 0 --baseline \
        --seed 12 --json out/s12.json          # and so on for more seeds
    python scripts/campaign_pool.py out/s*.json [--without corridor_14x3]
"""
from pathlib import Path
import sys

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fusion_nav.campaign_pool import PROG, main  # noqa: E402
from fusion_nav.cli.args import run_main  # noqa: E402

if __name__ == '__main__':
    sys.exit(run_main(PROG, main))
