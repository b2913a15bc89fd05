"""gear_rig_sim: a virtual spur gear test rig for ROS 2.

The physics is the translational spur gear model of the paper in ``docs/model.md`` (a pinion and
a gear on flexible bearings, six coordinates, time-varying pressure angle and contact ratio),
integrated with the Newmark method in numba kernels. Everything around the kernels is plain typed
Python: parameters, the simulator, and the sinks (ROS transport, MCAP recorder, Rerun viewer).
"""

__version__ = "0.1.0"

__all__ = ["__version__"]
