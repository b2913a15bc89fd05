"""The gear model: parameters, geometry, mesh stiffness, faults, the numba Newmark kernels, the
simulator that advances them, the sensor chain, torque profiles and the output channels.

Data flows ``params`` → ``simulator`` (``geometry`` → ``mesh`` / ``faults`` → ``dynamics``,
numba) → ``sensors`` → sample blocks of the ``signals`` channels. Nothing here knows a
middleware, a file format or a viewer.
"""
