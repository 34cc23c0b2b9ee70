"""brush_nodes: thin rclpy nodes over brush_sim and the `brush-cell` launcher."""
