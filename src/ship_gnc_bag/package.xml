<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ship_gnc_bag</name>
  <version>0.1.0</version>
  <description>The run's MCAP bag: its format and writer (the recorder node), reader, recovery after a killed recorder, replay with the original timing, and the report built from a bag.</description>
  <maintainer email="maintainers@users.noreply.shipgnc.example">ship-gnc maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>ship_gnc_common</exec_depend>
  <exec_depend>ship_gnc_run</exec_depend>
  <exec_depend>ship_guidance</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-shapely</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-mcap-pip</exec_depend>
  <exec_depend>python3-mcap-ros2-support-pip</exec_depend>
  <exec_depend>ship_gnc_model</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
