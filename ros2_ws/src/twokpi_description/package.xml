<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>twokpi_description</name>
  <version>0.1.0</version>
  <description>The 2kπ juggling robot's URDF (geometry, inertia, limits) and robot parameters (encoders, clocks, g, l_H): the single source of truth.</description>
  <maintainer email="twokpi@example.org">twokpi developers</maintainer>
  <license>BSD-3-Clause</license>

  <exec_depend>ament_index_python</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
