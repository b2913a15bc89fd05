"""Which messages a block of samples makes: one schedule for the live rig and the recorder.

For a block of consecutive samples (``data[channel, sample]``, the first at global sample
index ``first``) the rig's topics get, in log-time order:

- the per-quantity topics (``~/pressure_angle``, ``~/contact_ratio``, ``~/mesh_deformation``,
  ``~/accel``, ``~/joint_states``) for every sample whose global index is a multiple of
  ``output.sample_rate / rig.publish_rate`` (a grid in *simulated* time, so where the blocks
  are cut does not matter);
- ``~/signals``: the whole block, lossless;
- ``/clock`` (if ``rig.publish_clock``): the time of the newest sample;
- ``~/events``: each event the model reported (:meth:`MessageSchedule.event_messages`).

Each message carries its log time: the simulation time of the sample it describes, ns. The
live rig publishes exactly these and hands the same objects to its recorder; a batch
recording cuts its blocks at whole ticks and feeds them through the same schedule.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from gear_rig_sim.messages import cdr
from gear_rig_sim.messages import interface as msgs
from gear_rig_sim.model.channels import INDEX, N_CHANNELS
from gear_rig_sim.model.events import Event
from gear_rig_sim.model.params import Parameters, signal_rows
from gear_rig_sim.model.sensors import KeptRows


class Outgoing:
    """One message for one of the rig's topics: its value and its CDR, each made once, when
    first read.

    A message built from a value (``Outgoing(key, msg, stamp)``) is serialized on demand; the
    per-quantity topics and ``~/signals`` (:meth:`quantity`, :meth:`signals`) are serialized from
    the sample's numbers (:func:`~gear_rig_sim.messages.cdr.quantity_cdr`) and their value is
    only made for a reader of :attr:`msg` (a test, the batch recorder), the same value either way.
    """

    __slots__ = ("_cdr", "_make", "_msg", "_samples", "key", "stamp")

    def __init__(self, key: str, msg: Any, stamp: int) -> None:
        self.key = key  #: the topic's key in :data:`gear_rig_sim.messages.interface.TOPICS`
        self.stamp = stamp  #: ns, simulation time of the sample it describes (a recording's log time)
        self._msg = msg
        self._cdr: bytes | None = None
        self._make: Callable[[], Any] | None = None
        self._samples: int | None = None

    @classmethod
    def packed(cls, key: str, stamp: int, data: bytes, make: Callable[[], Any]) -> Outgoing:
        """A message whose CDR ``data`` was written from its numbers; ``make()`` gives its value."""
        out = cls(key, None, stamp)
        out._cdr, out._make = data, make
        return out

    @classmethod
    def quantity(cls, key: str, stamp: int, t: float, values: list[float]) -> Outgoing:
        """A per-quantity topic's message of a sample at ``t`` (s, stamped ``stamp`` ns) whose
        channels (:data:`~gear_rig_sim.messages.interface.QUANTITY_FIELDS`) have ``values``."""
        data = cdr.quantity_cdr(key, stamp, values)
        return cls.packed(key, stamp, data, lambda: msgs.quantity_message(key, t, values))

    @classmethod
    def signals(cls, stamp: int, label: str, block: np.ndarray) -> Outgoing:
        """``~/signals`` of a C-contiguous block whose channels ``label`` names."""
        out = cls.packed("signals", stamp, cdr.signals_cdr(label, block), lambda: msgs.signals_array_msg(label, block))
        out._samples = block.shape[1]
        return out

    @classmethod
    def clock(cls, stamp: int, t: float) -> Outgoing:
        """``/clock`` at ``t`` (s), stamped ``stamp`` ns."""
        return cls.packed("clock", stamp, cdr.clock_cdr(stamp), lambda: msgs.clock_msg(t))

    @property
    def samples(self) -> int:
        """The samples a ``~/signals`` message carries (0 for the other topics), without making
        its value where it was packed."""
        if self._samples is None:
            self._samples = int(self.msg.layout.dim[1].size) if self.key == "signals" else 0
        return self._samples

    @property
    def msg(self) -> Any:
        """The message, a rosbags Jazzy message value."""
        if self._msg is None and self._make is not None:
            self._msg, self._make = self._make(), None
        return self._msg

    @property
    def cdr(self) -> bytes:
        """The message as CDR, serialized once for the transport and the recorder alike."""
        if self._cdr is None:
            self._cdr = cdr.serialize(self._msg, msgs.TOPICS[self.key].msgtype)
        return self._cdr


def stamp_ns(t: float) -> int:
    """A simulation time (s) as integer nanoseconds."""
    return int(round(t * 1e9))


def _quantity_layout() -> tuple[np.ndarray, tuple[tuple[str, slice], ...]]:
    """The rows a per-quantity sample reads (``t`` first) and each topic's slice of the values
    after ``t``."""
    rows = [INDEX[name] for fields in msgs.QUANTITY_FIELDS.values() for name in fields]
    slices, at = [], 0
    for key, fields in msgs.QUANTITY_FIELDS.items():
        slices.append((key, slice(at, at + len(fields))))
        at += len(fields)
    return np.array([INDEX["t"], *rows]), tuple(slices)


_QUANTITY_ROWS, _QUANTITY_SLICES = _quantity_layout()


class MessageSchedule:
    """The block → messages rule of the rig's topics (see the module docstring)."""

    def __init__(self, params: Parameters) -> None:
        self.stride = max(1, round(params.output.sample_rate / params.rig.publish_rate))
        self.publish_clock = params.rig.publish_clock
        self.rows = signal_rows(params)  #: the rows ~/signals carries (None: all)

    def kept_rows(self) -> KeptRows:
        """The rows these messages read: ``~/signals``' at every sample, the per-quantity
        topics' on their grid (a simulator that feeds only this schedule computes no others)."""
        full = tuple(range(N_CHANNELS)) if self.rows is None else self.rows
        return KeptRows(full, tuple(r for r in msgs.QUANTITY_ROWS if r not in full), self.stride)

    def messages(self, data: np.ndarray, first: int) -> list[Outgoing]:
        """The messages of the block ``data`` whose first sample has global index ``first``."""
        n = data.shape[1]
        if n == 0:
            return []
        t = data[INDEX["t"]]
        out: list[Outgoing] = []
        start = -(-first // self.stride) * self.stride
        quantity = Outgoing.quantity
        for column in range(start - first, n, self.stride):
            at, *values = data[_QUANTITY_ROWS, column].tolist()  # t (s), then the fields
            stamp = stamp_ns(at)
            for key, fields in _QUANTITY_SLICES:
                out.append(quantity(key, stamp, at, values[fields]))
        last = float(t[-1])
        newest = stamp_ns(last)
        out.append(Outgoing.signals(newest, *msgs.signals_rows(data, self.rows)))
        if self.publish_clock:
            out.append(Outgoing.clock(newest, last))
        return out

    @staticmethod
    def event_messages(events: list[Event]) -> list[Outgoing]:
        """``~/events``: a message per event, at its simulated time."""
        return [Outgoing("events", msgs.events_msg(event), stamp_ns(event.time)) for event in events]


__all__ = ["MessageSchedule", "Outgoing", "stamp_ns"]
