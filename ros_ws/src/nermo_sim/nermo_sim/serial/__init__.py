"""The real robot's serial link: wire protocol codec (protocol), the `serial_bridge` ROS node
(bridge_node) and a robot emulator on a pseudo-terminal backed by the simulator (emulator).

protocol and emulator import no rclpy; see docs/serial-protocol.md.
"""
