"""Raw (serialised) subscriptions to the stack's topics, shared by the recorder and the
Foxglove bridge: the message class of a type name and a QoS matching its publisher."""
from __future__ import annotations

import importlib

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from fusion_nav.bag.topics import TopicQos


def message_class(msgtype: str):
    """The rclpy message class of 'pkg/msg/Name', or None when the package is not installed."""
    pkg, _, name = msgtype.split('/')
    try:
        return getattr(importlib.import_module(f'{pkg}.msg'), name)
    except (ImportError, AttributeError):
        return None


def subscription_qos(qos: TopicQos, depth: int) -> QoSProfile:
    """A subscription matching a publisher offering ``qos`` (latched topics deliver their last
    message to a late-joining subscriber)."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=max(depth, qos.depth),
        reliability=ReliabilityPolicy.RELIABLE if qos.reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=(DurabilityPolicy.TRANSIENT_LOCAL if qos.transient_local
                    else DurabilityPolicy.VOLATILE))
