<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ship_navigation</name>
  <version>0.1.0</version>
  <description>Navigation block (thesis 3.4): frame transform, state generation for the MPC and an optional extended Kalman filter, as a ROS 2 node.</description>
  <maintainer email="maintainers@users.noreply.shipgnc.example">ship-gnc maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>ship_gnc_common</exec_depend>
  <exec_depend>ship_gnc_model</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
