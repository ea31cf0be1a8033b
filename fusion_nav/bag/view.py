"""A top view of a recorded run, read from the bag alone (what Foxglove's 3D panel shows): the
map, the ground-truth obstacles and the robot's footprint, the plan, the local plan, the
driven track and one scan placed through the recorded TF (``map -> odom -> base_link ->
base_scan``)."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from fusion_nav.bag.writer import typestore


def _compose(a, b):
    """Pose ``b`` (x, y, yaw) given in frame ``a`` (x, y, yaw) -> in a's parent."""
    c, s = math.cos(a[2]), math.sin(a[2])
    return (a[0] + c * b[0] - s * b[1], a[1] + s * b[0] + c * b[1], a[2] + b[2])


def _tf_pose(t):
    from fusion_nav.bag.messages import yaw_of
    tr = t.transform.translation
    return (tr.x, tr.y, yaw_of(t.transform.rotation))


def read_scene(bag: str | Path, at_s: float | None = None) -> dict:
    """The run at simulated time ``at_s`` (default: the middle of the drive): grid info and
    cells, obstacle shapes, last plan, local plan, track so far, and that scan's end points
    in the map frame."""
    from rosbags.rosbag2 import Reader
    ts = typestore()
    topics = {'/map', '/plan', '/local_plan', '/odom', '/scan', '/tf', '/tf_static',
              '/sim/obstacles'}
    raw: dict[str, list] = {t: [] for t in topics}       # decoded only where drawn
    types = {}
    with Reader(bag) as reader:
        conns = [c for c in reader.connections if c.topic in topics]
        types = {c.topic: c.msgtype for c in conns}
        for c, t, data in reader.messages(connections=conns):
            raw[c.topic].append((t * 1e-9, bytes(data)))

    def decode(topic, data):
        return ts.deserialize_cdr(data, types[topic])
    odom_t = np.array([t for t, _ in raw['/odom']])
    if at_s is None:
        at_s = 0.5 * (odom_t[0] + odom_t[-1])

    def upto(topic):
        return [d for t, d in raw[topic] if t <= at_s + 1e-9]

    def last_before(topic):
        items = upto(topic)
        return decode(topic, items[-1]) if items else None
    from fusion_nav.bag.cdr import read_odometry
    grid = decode('/map', raw['/map'][-1][1])
    track = np.array([read_odometry(d)[3][:2] for d in upto('/odom')]).reshape(-1, 2)
    plan = last_before('/plan')
    local = last_before('/local_plan')
    markers = last_before('/sim/obstacles')
    scan = last_before('/scan')
    # TF chain to the scan's frame: the latest dynamic transforms + the static ones
    edges = {}
    for data in [d for _, d in raw['/tf_static']] + upto('/tf')[-1:]:
        for t in decode('/tf', data).transforms:
            edges[t.child_frame_id] = (t.header.frame_id, _tf_pose(t))
    scan_xy = np.zeros((0, 2))
    if scan is not None:
        frame, pose = scan.header.frame_id, (0.0, 0.0, 0.0)
        while frame in edges:
            parent, tf = edges[frame]
            pose, frame = _compose(tf, pose), parent
        r = np.asarray(scan.ranges, float)
        a = scan.angle_min + scan.angle_increment * np.arange(len(r)) + pose[2]
        ok = np.isfinite(r) & (r >= scan.range_min) & (r <= scan.range_max)
        scan_xy = np.stack([pose[0] + r[ok] * np.cos(a[ok]), pose[1] + r[ok] * np.sin(a[ok])], 1)
        scan_frame_root = frame
    else:
        scan_frame_root = None

    def path_xy(msg):
        return np.array([[p.pose.position.x, p.pose.position.y] for p in msg.poses]) \
            if msg is not None and msg.poses else np.zeros((0, 2))
    info = grid.info
    return {'t': at_s, 'resolution': info.resolution, 'width': info.width,
            'height': info.height, 'origin': (info.origin.position.x, info.origin.position.y),
            'cells': np.asarray(grid.data, np.int8).reshape(info.height, info.width),
            'markers': [] if markers is None else markers.markers, 'plan': path_xy(plan),
            'local_plan': path_xy(local), 'track': track, 'scan_xy': scan_xy,
            'scan_root_frame': scan_frame_root}


def render(bag: str | Path, out_png: str | Path, at_s: float | None = None) -> dict:
    """Draw ``read_scene`` to a PNG; returns the scene."""
    import matplotlib
    matplotlib.use('Agg')
    from matplotlib.patches import Circle, Rectangle
    import matplotlib.pyplot as plt
    s = read_scene(bag, at_s)
    ox, oy = s['origin']
    extent = (ox, ox + s['width'] * s['resolution'], oy, oy + s['height'] * s['resolution'])
    shade = np.where(s['cells'] == 100, 0.15, np.where(s['cells'] < 0, 0.5, 0.92))
    fig, ax = plt.subplots(figsize=(7.5, 7.5), facecolor='#1e1e24')
    try:
        ax.set_facecolor('#1e1e24')
        ax.imshow(shade, cmap='gray', vmin=0, vmax=1, origin='lower', extent=extent,
                  interpolation='nearest')
        for mk in s['markers']:
            x, y = mk.pose.position.x, mk.pose.position.y
            rgba = (mk.color.r, mk.color.g, mk.color.b, mk.color.a)
            if mk.type == 1:
                ax.add_patch(Rectangle((x - mk.scale.x / 2, y - mk.scale.y / 2), mk.scale.x,
                                       mk.scale.y, color=rgba))
            else:
                ax.add_patch(Circle((x, y), mk.scale.x / 2, color=rgba))
        if len(s['plan']):
            ax.plot(*s['plan'].T, color='#2ecc71', lw=1.6, label='/plan')
        if len(s['track']):
            ax.plot(*s['track'].T, color='#3498db', lw=2.0, label='/odom (track)')
        if len(s['local_plan']):
            ax.plot(*s['local_plan'].T, color='#f1c40f', lw=2.5, label='/local_plan')
        if len(s['scan_xy']):
            ax.scatter(*s['scan_xy'].T, s=4, color='#e74c3c', label='/scan (through /tf)')
        ax.set_xlim(extent[:2])
        ax.set_ylim(extent[2:])
        ax.set_aspect('equal')
        ax.tick_params(colors='#cccccc')
        ax.set_title(f'replayed from {Path(bag).name} at t = {s["t"]:.1f} s (sim)',
                     color='#eeeeee')
        ax.legend(loc='lower right', fontsize=8, facecolor='#2b2b33', labelcolor='#eeeeee')
        Path(out_png).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(out_png, dpi=110, bbox_inches='tight', facecolor=fig.get_facecolor())
    finally:
        plt.close(fig)
    return s
