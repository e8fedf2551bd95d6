<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>nermo_policy</name>
  <version>0.1.0</version>
  <description>Foot-polar action decoder (gait clock + leg IK), Gymnasium environment, multifunctional reward, PPO training/evaluation and the policy node.</description>
  <maintainer email="dev@nermo-stack.org">NeRmo stack developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>nermo_msgs</exec_depend>
  <exec_depend>nermo_sim</exec_depend>
  <exec_depend>nermo_perception</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-pil</exec_depend>  <!-- episode_video's GIFs; MuJoCo's offscreen rendering needs libegl1 + Mesa -->
  <exec_depend>ros2launch</exec_depend>  <!-- launch/nermo_stack.launch.py imports launch and launch_ros -->
  <!-- pip only, at the versions pinned in requirements/python.txt: gymnasium, stable-baselines3,
       torch (CPU), rosbags (episode_video's bags), mujoco (also through nermo_sim) -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-flake8</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
