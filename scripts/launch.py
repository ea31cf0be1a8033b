#!/usr/bin/env python3
"""Start the fusion_nav ROS 2 stack and drive the simulated XQ-5 (see fusion_nav.launcher).

    python scripts/launch.py --map maps/paper_30x30.yaml --start 5 2 1.57 --goal 23 25 \
        --obstacles 2 --seed 1 --metrics out/metrics.json --plot out/run.png
"""
from pathlib import Path
import sys

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fusion_nav.launcher import main  # noqa: E402

if __name__ == '__main__':
    sys.exit(main())
