<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ship_gnc_bringup</name>
  <version>0.1.0</version>
  <description>What starts and watches a ship-gnc graph: the ship-gnc command (run, report, recover, replay, sweep), the multi-process harness (each node its own process, as ros2 run starts it, on a private localhost-only ROS domain), the run monitor and end-of-run waits, and docking.launch.py.</description>
  <maintainer email="maintainers@users.noreply.shipgnc.example">ship-gnc maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>ship_gnc_common</exec_depend>
  <exec_depend>ship_gnc_run</exec_depend>
  <exec_depend>ship_gnc_bag</exec_depend>
  <exec_depend>ship_gnc_sim</exec_depend>
  <exec_depend>ship_gnc_model</exec_depend>
  <exec_depend>ship_plant</exec_depend>
  <exec_depend>ship_navigation</exec_depend>
  <exec_depend>ship_mpc</exec_depend>
  <exec_depend>ship_guidance</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-foxglove-sdk-pip</exec_depend>
  <exec_depend>domain_coordinator</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
