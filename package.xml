<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>gear_rig_sim</name>
  <version>0.1.0</version>
  <description>Virtual spur gear test rig: a numba Newmark model of a pinion and gear on flexible bearings
  (time-varying pressure angle and contact ratio), driven in real time as a ROS 2 node, recorded to MCAP
  and viewed in Rerun.</description>
  <maintainer email="gear-rig-sim@example.com">gear_rig_sim developers</maintainer>
  <license>Apache-2.0</license>

  <!-- Python 3.11-3.13 (setup.py python_requires): rerun-sdk 0.41 needs 3.11, ROS 2 Jazzy's
       wheels stop at 3.13. Every distribution the package and its tests import is declared
       here (test/test_colcon.py checks it against the imports): rosdep keys of the system
       packages, and rosdep's "-pip" keys where a package comes only from PyPI. -->

  <!-- ament_python builds with setuptools -->
  <buildtool_depend>python3-setuptools</buildtool_depend>

  <!-- ROS 2 -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>ament_index_python</exec_depend>

  <!-- the model, the recordings, the views (setup.py install_requires and extras) -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-zstandard</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-mcap-pip</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-rerun-sdk-pip</exec_depend>
  <exec_depend>python3-cyclonedds-pip</exec_depend>
  <exec_depend>python3-dask</exec_depend>
  <exec_depend>python3-distributed-pip</exec_depend>
  <exec_depend>python3-fsspec-pip</exec_depend>
  <exec_depend>python3-pandas</exec_depend>
  <exec_depend>python3-pyarrow-pip</exec_depend>
  <exec_depend>python3-h5py</exec_depend>

  <!-- the tests (setup.py's test extra): pytest tiers, the linters as a ROS package runs them
       (the pytest "linter" marker), the independent MCAP decoder, the S3 stand-in, the browser
       driver, colcon itself, DuckDB over the exported Parquet -->
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-mypy</test_depend>
  <test_depend>python3-ruff-pip</test_depend>
  <test_depend>python3-mcap-ros2-support-pip</test_depend>
  <test_depend>python3-moto-pip</test_depend>
  <test_depend>python3-s3fs-pip</test_depend>
  <test_depend>python3-playwright-pip</test_depend>
  <test_depend>python3-pil</test_depend>
  <test_depend>python3-colcon-common-extensions</test_depend>
  <test_depend>python3-duckdb-pip</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
