"""brush_msgs_py: the ROS contract (topics, types, QoS, frames) and numpy <-> message conversions.

- :mod:`brush_msgs_py.contract`: topic table, ``topic_name``, ``qos_profile``, frames.
- :mod:`brush_msgs_py.conversions`: numpy <-> Image, PointCloud2, WrenchStamped,
  PoseArray, MapMetaData (one module per kind: image, pointcloud, geometry, stamps).
- :mod:`brush_msgs_py.schema`: ``ros2msg`` schema text as rosbag2 writes it.
- :mod:`brush_msgs_py.qos_yaml`: QoS profiles <-> rosbag2's ``offered_qos_profiles`` YAML.

rclpy and the message packages are imported lazily inside functions.
"""
