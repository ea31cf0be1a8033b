"""Recordings of fusion_nav runs as rosbag2 MCAP files (``rosbags``, no ROS install needed).

``topics``: the recorded topics with their types and QoS; ``writer``: the bag writer and a
message builder on the Jazzy type store; ``sim_record``: a ``python -m fusion_nav sim`` run
written with simulated timestamps. The ROS stack's recorder node is ``nodes/recorder``.
"""
