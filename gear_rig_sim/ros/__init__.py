"""The rig as a ROS 2 node: the real-time rig that paces the simulator and publishes its blocks
(``rig``, with ``pacing``, ``commands``, ``diagnostics``), the rig as a managed node
(``lifecycle``), ROS 2 params files (``params_file``) and QoS overrides (``qos_overrides``),
and the middleware seam (``transport``: rclpy and Cyclone DDS, the only modules that know a
middleware). The messages it publishes are :mod:`gear_rig_sim.messages`'.
"""
