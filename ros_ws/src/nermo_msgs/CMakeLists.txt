cmake_minimum_required(VERSION 3.8)
project(nermo_msgs)

find_package(ament_cmake REQUIRED)
find_package(ament_cmake_python REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(builtin_interfaces REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/SineFeatures.msg"
  "msg/EnvFeatures.msg"
  "msg/FootPolarAction.msg"
  "msg/StrideEvent.msg"
  "srv/ResetSimulation.srv"
  DEPENDENCIES std_msgs builtin_interfaces
)

# Topic and service names of the stack, importable as `nermo_topics`.
ament_python_install_package(nermo_topics PACKAGE_DIR python/nermo_topics)

ament_export_dependencies(rosidl_default_runtime)

if(BUILD_TESTING)
  # test/ holds pytest files (message round trips, stamp helpers): `colcon test` runs them
  find_package(ament_cmake_pytest REQUIRED)
  ament_add_pytest_test(nermo_msgs_pytest test TIMEOUT 120)
endif()
ament_package()
