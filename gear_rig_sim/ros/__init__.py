"""The rig as a ROS 2 node: the message types (``messages``), the real-time rig that paces the
simulator and publishes its blocks (``rig``), and the middleware seam (``transport``: rclpy
and Cyclone DDS, the only modules that know a middleware).
"""
