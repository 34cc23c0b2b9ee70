"""MCAP bags in rosbag2 (Jazzy) layout: writer, reader with recovery, metadata, info/check."""
