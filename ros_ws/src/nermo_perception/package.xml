<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>nermo_perception</name>
  <version>0.1.0</version>
  <description>Stride-windowed FFT features of the IMU stream (the paper's Env vectors), as a numpy library and a node.</description>
  <maintainer email="dev@nermo-stack.org">NeRmo stack developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>nermo_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <exec_depend>ament_index_python</exec_depend>
  <!-- pip only: rosbags and mcap (bagio: the bag I/O of ./nermo figures, video and replay), see requirements/python.txt -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-flake8</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
