<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>nermo_sim</name>
  <version>0.1.0</version>
  <description>MuJoCo digital twin of the NeRmo rat robot: robot model, terrains, GY-521 IMU noise model, the sim node and the real robot's serial bridge.</description>
  <maintainer email="dev@nermo-stack.org">NeRmo stack developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>nermo_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-serial</exec_depend>

  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- pip: mujoco at the version pinned in requirements/python.txt (every result is bit for bit on
       that version). rosdep's pip key python3-mujoco-pip is not declared: it would install an
       unpinned MuJoCo into the system Python. -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-flake8</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
