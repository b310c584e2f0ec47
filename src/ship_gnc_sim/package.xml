<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ship_gnc_sim</name>
  <version>0.1.0</version>
  <description>The closed loop without ROS processes: the ControlLoop, the direct simulator (the graph's step objects wired in one process, bit-identical to the graph), sweeps, docking studies and the MPC experiments.</description>
  <maintainer email="maintainers@users.noreply.shipgnc.example">ship-gnc maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>ship_gnc_common</exec_depend>
  <exec_depend>ship_gnc_run</exec_depend>
  <exec_depend>ship_gnc_bag</exec_depend>
  <exec_depend>ship_plant</exec_depend>
  <exec_depend>ship_navigation</exec_depend>
  <exec_depend>ship_mpc</exec_depend>
  <exec_depend>ship_guidance</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-shapely</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-pydantic</exec_depend>
  <exec_depend>python3-dask</exec_depend>
  <exec_depend>python3-distributed</exec_depend>
  <exec_depend>python3-psutil</exec_depend>
  <exec_depend>python3-pandas</exec_depend>
  <exec_depend>python3-threadpoolctl</exec_depend>
  <exec_depend>ship_gnc_model</exec_depend>
  <exec_depend>std_msgs</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
