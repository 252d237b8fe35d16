<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>bearing_ros</name>
  <version>0.2.0</version>
  <description>Physics-based rolling-bearing vibration simulator (nonlinear 6-DOF deep-groove ball
    bearing model with radial clearance and race defects) and a condition monitor with fault
    detection and clearance-health estimation, with MCAP recording and replay.</description>
  <maintainer email="dev@bearing-ros.invalid">bearing_ros developers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_python</buildtool_depend>

  <!-- Every runtime dependency of setup.py's install_requires, and the test extra's as
       test_depend: test/test_packaging.py maps one to the other by a single table and fails when
       either side gains or loses one. Keys are rosdep's: the ROS packages by name; Python
       packages as python3-NAME where the distributions package them (python3-numpy ... are in
       rosdep's python.yaml; python3-zstandard, python3-lz4, python3-dask and
       python3-distributed name Debian's and Ubuntu's packages but had no rosdep rule yet when
       this was written); PyPI-only packages by rosdep's pip convention, python3-NAME-pip
       (mcap, mcap-ros2-support, pyarrow, rosbags, ruff). A key without a rule needs one (a
       rosdistro pull request, or a local rosdep source) before `rosdep install` resolves it;
       the pip wheels install everything through setup.py. -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rmw_fastrtps_cpp</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>ros2launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-pil</exec_depend>
  <exec_depend>python3-mcap-pip</exec_depend>
  <exec_depend>python3-mcap-ros2-support-pip</exec_depend>
  <exec_depend>python3-zstandard</exec_depend>
  <exec_depend>python3-lz4</exec_depend>
  <exec_depend>python3-dask</exec_depend>
  <exec_depend>python3-distributed</exec_depend>
  <exec_depend>python3-pyarrow-pip</exec_depend>
  <exec_depend>python3-pandas</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-xdist</test_depend>
  <test_depend>python3-rosbags-pip</test_depend>
  <test_depend>python3-ruff-pip</test_depend>
  <test_depend>python3-sklearn</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
