<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>brush_cell</name>
  <version>0.1.0</version>
  <description>Digital twin of robotic brushing cells: Warp DEM of abrasive brushes, LLTS clamp
    detection, ROS 2 nodes (twin, vision, robot and LLTS emulators, recorder), MCAP recording.
    Executables: twin, vision, robot_emulator, llts_emulator, recorder (ros2 run brush_cell NAME);
    launch files: twin_robot.launch.yaml, vision_llts.launch.yaml.</description>
  <maintainer email="brush-cell@example.org">brush cell project</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_python</buildtool_depend>

  <!-- ROS packages the code imports -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>ros2launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <!-- Python packages with rosdep keys -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-pydantic</exec_depend>
  <!-- PyPI only (pip install, versions pinned in pyproject.toml): warp-lang, mcap,
       mcap-ros2-support, foxglove-sdk -->
  <exec_depend>python3-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
