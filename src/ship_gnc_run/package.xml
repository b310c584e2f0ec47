<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ship_gnc_run</name>
  <version>0.1.0</version>
  <description>What a run of the stack is, whatever its transport: every node's parameters for a scenario (stack_parameters), the checks before any node starts, and the outcome judge with its exit codes. No rclpy.</description>
  <maintainer email="maintainers@users.noreply.shipgnc.example">ship-gnc maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>ship_gnc_common</exec_depend>
  <exec_depend>ship_plant</exec_depend>
  <exec_depend>ship_navigation</exec_depend>
  <exec_depend>ship_mpc</exec_depend>
  <exec_depend>ship_guidance</exec_depend>
  <exec_depend>python3-shapely</exec_depend>
  <exec_depend>ship_gnc_model</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
