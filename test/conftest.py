"""Suite-wide pytest set-up: only the ROS fixtures (per-test ROS_DOMAIN_ID, child reaping)."""
from ros_fixtures import *  # noqa: F401,F403  (fixtures: ros_env, ros_domain, children)
