"""The package's exceptions: one base class, a few specific ones."""


class GearRigError(Exception):
    """Base class of every error raised by gear_rig_sim."""


class ConfigError(GearRigError):
    """A parameter file, override or value is invalid; the message names the key."""

    def __init__(self, key: str, problem: str) -> None:
        self.key = key
        self.problem = problem
        super().__init__(f"{key}: {problem}" if key else problem)


class SimulationError(GearRigError):
    """The integrator failed (non-convergence, non-finite state, impossible geometry)."""


class TransportError(GearRigError):
    """A middleware (rclpy or Cyclone DDS) could not be used."""


class RecorderError(GearRigError):
    """An MCAP file could not be written in the requested way."""


class DatasetError(GearRigError):
    """A recorded file could not be read (not MCAP, truncated, missing channels)."""
