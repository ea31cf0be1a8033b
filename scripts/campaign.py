#!/usr/bin/env python3
"""Many seeded navigation scenarios on many maps, one table (see fusion_nav.campaign).

    python scripts/campaign.py --mode sim --runs 60 --moving 0 --json out/campaign.json \
        --sheet out/campaign_failed.png
    python scripts/campaign.py --mode both --runs 10 --maps maps/paper_30x30.yaml
    python scripts/campaign.py --mode sim --runs 60 --moving 2 4 --obstacles 0 --baseline
"""
from pathlib import Path
import sys

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fusion_nav.campaign import main  # noqa: E402

if __name__ == '__main__':
    sys.exit(main())
