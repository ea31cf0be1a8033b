"""Reference DWA decisions from the code without moving obstacles (run against main)."""
import json
import math
import sys

import numpy as np

from fusion_nav.core.control.dwa import DWAPlanner
from fusion_nav.core.control.presets import load_preset


def scenes():
    rng = np.random.default_rng(2026)
    for preset in ('paper', 'xq5'):
        robot, cfg = load_preset(preset)
        for method in ('grid', 'kdtree'):
            for k in range(3):
                pose = [float(rng.uniform(-1, 1)), float(rng.uniform(-1, 1)),
                        float(rng.uniform(-3, 3))]
                vel = [float(rng.uniform(0, robot.v_max)), float(rng.uniform(-0.3, 0.3))]
                goal = [pose[0] + float(rng.uniform(2, 4)), pose[1] + float(rng.uniform(-2, 2))]
                ang = rng.uniform(-math.pi, math.pi, 40)
                dist = rng.uniform(0.9, 3.5, 40)
                obs = np.stack([pose[0] + dist * np.cos(ang), pose[1] + dist * np.sin(ang)], 1)
                yield preset, method, pose, vel, goal, obs.tolist()


out = []
for preset, method, pose, vel, goal, obs in scenes():
    robot, cfg = load_preset(preset)
    from dataclasses import replace
    pl = DWAPlanner(robot, replace(cfg, clearance_method=method))
    r = pl.compute(pose, vel, goal, np.array(obs))
    out.append({'preset': preset, 'method': method, 'pose': pose, 'velocity': vel, 'goal': goal,
                'obstacles': obs, 'v': r.v.hex(), 'w': r.w.hex(), 'best': r.best,
                'scores': [float(s).hex() for s in r.scores],
                'clearance': [float(c).hex() for c in r.clearance]})
json.dump(out, open(sys.argv[1], 'w'))
print(len(out), [o['best'] for o in out])
