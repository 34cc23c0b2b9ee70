"""brush_msgs_py: the ROS contract (topics, types, QoS, frames) and numpy <-> message conversions."""
