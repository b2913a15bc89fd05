"""The recorder sink: the rig's topics into an MCAP file (parallel to :mod:`gear_rig_sim.viewer.sink`).

:class:`RecorderSink` turns what the rig produces (the messages a live run published, or the
sample blocks of a batch run) into the messages of the live node's topics and hands them to a
:class:`~gear_rig_sim.recording.recorder.Recorder`, with the run's metadata and parameter file.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import Any, Protocol

import numpy as np

from gear_rig_sim import __version__
from gear_rig_sim.errors import RecorderError
from gear_rig_sim.messages.interface import NODE_NAME, OK, TOPICS, QosProfile, diagnostics_msg, resolve_topic
from gear_rig_sim.messages.schedule import MessageSchedule, Outgoing, stamp_ns
from gear_rig_sim.model.channels import CHANNELS, INDEX
from gear_rig_sim.model.events import Event
from gear_rig_sim.model.params import Parameters
from gear_rig_sim.recording.mcapfile import ZSTD_LEVEL
from gear_rig_sim.recording.recorder import Channel, ChunkPolicy, Recorder
from gear_rig_sim.recording.rosbag2 import (
    LABEL_PREFIX,
    METADATA_NAME,
    VERSION_KEY,
    dump_yaml,
    offered_qos,
    run_metadata,
    unflatten,
)


def _spec_qos(qos: QosProfile) -> list[dict[str, Any]]:
    return offered_qos(
        "reliable" if qos.reliable else "best_effort",
        "transient_local" if qos.transient_local else "volatile",
    )


class _Block(Protocol):
    """What :meth:`RecorderSink.write` needs of a sample block."""

    @property
    def data(self) -> np.ndarray: ...

    @property
    def sample_period(self) -> float: ...


class RecorderSink:
    """The recorder sink: the live node's topics (docs/interfaces.md) into an MCAP file.

    - Live (:meth:`write_messages`): the messages the rig published, as it published them
      (its :class:`~gear_rig_sim.messages.schedule.MessageSchedule`, its ``/diagnostics``).
    - Batch (:meth:`write`): sample blocks cut at the live rig's ticks (``output.sample_rate /
      rig.tick_rate`` samples, on the global sample index, so the layout does not depend on how
      the caller cuts its blocks), each through the same schedule; ``/diagnostics`` once per
      simulated second.

    Log time = the simulation time of the sample a message describes (ns).

    Opening writes the :data:`~gear_rig_sim.recording.rosbag2.METADATA_NAME` record (parameters,
    labels, version) first, then attaches the resolved parameters (``parameters.yaml``, loadable
    with ``--config``) and the config file, if any.

    Args:
        path: the ``.mcap`` file to create.
        params: the resolved parameters of the run.
        labels: scenario labels (name → value), stored as strings.
        overrides: the ``--set`` overrides of the run (stored as JSON).
        config_path: the parameter file the run started from (attached verbatim).
        atomic, chunks, zstd_level: see :class:`~gear_rig_sim.recording.recorder.Recorder`.
        resolve: a topic name as the node resolves it (``~/x`` → ``/<ns>/<node>/x``; default:
            the node ``gear_rig`` without namespace).
    """

    def __init__(
        self,
        path: str | Path,
        params: Parameters,
        *,
        labels: Mapping[str, Any] | None = None,
        overrides: Mapping[str, Any] | None = None,
        config_path: str | Path | None = None,
        atomic: bool = False,
        chunks: ChunkPolicy | None = None,
        zstd_level: int = ZSTD_LEVEL,
        resolve: Callable[[str], str] = resolve_topic,
    ) -> None:
        self.params = params
        self._resolve = resolve
        self._schedule = MessageSchedule(params)
        self.labels = {str(k): str(v) for k, v in (labels or {}).items()}
        self.overrides = dict(overrides or {})
        self.config_path = Path(config_path) if config_path is not None else None
        if self.config_path is not None and not self.config_path.is_file():
            raise RecorderError(f"{self.config_path}: the config file to attach does not exist")
        custom = {"model": params.model, VERSION_KEY: __version__}
        custom.update({f"{LABEL_PREFIX}{k}": v for k, v in self.labels.items()})
        self.recorder = Recorder(path, atomic=atomic, chunks=chunks, zstd_level=zstd_level, custom_data=custom)
        self.samples_per_message = params.samples_per_tick
        self.diagnostics_every = max(1, round(params.output.sample_rate))
        self._period = params.sample_period
        self._handles: dict[str, Channel] = {}
        self._samples = 0
        self._started = 0.0

    @property
    def channels(self) -> tuple[str, ...]:
        """The channels the recording's ``~/signals`` carries (``output.channels``)."""
        rows = self._schedule.rows
        return CHANNELS if rows is None else tuple(CHANNELS[r] for r in rows)

    @property
    def path(self) -> Path:
        """The final file name."""
        return self.recorder.path

    @property
    def samples(self) -> int:
        """Samples written so far."""
        return self._samples

    def open(self) -> None:
        """Open the file, register the topics, write the metadata and attachments."""
        rec = self.recorder
        rec.open()
        for key, spec in TOPICS.items():
            if spec.incoming or (key == "clock" and not self.params.rig.publish_clock):
                continue
            self._handles[key] = rec.add_channel(self._resolve(spec.name), spec.msgtype, _spec_qos(spec.qos))
        flat = self.params.to_flat()
        config = str(self.config_path) if self.config_path is not None else ""
        rec.add_metadata(
            METADATA_NAME, run_metadata(flat, self.labels, self.overrides, config, self.channels)
        )
        resolved = dump_yaml({NODE_NAME: {"ros__parameters": unflatten(flat)}})
        rec.add_attachment("parameters.yaml", resolved.encode(), "application/yaml")
        if self.config_path is not None:
            try:
                text = self.config_path.read_bytes()
            except OSError as exc:
                raise RecorderError(f"{self.config_path}: cannot read ({exc.strerror})") from None
            rec.add_attachment(self.config_path.name, text, "application/yaml")
        self._started = time.perf_counter()

    def write(self, block: _Block, events: Sequence[Event] = ()) -> None:
        """Record one sample block (rows in :data:`CHANNELS` order; not to be changed after).

        The messages are built and serialized on the writer thread.

        Args:
            block: a :class:`~gear_rig_sim.model.simulator.SampleBlock` (or anything with ``data``).
            events: the model's events of the block (``Simulator.take_events``), on ``~/events``.
        """
        if events:
            h = self._handles
            self.recorder.write_deferred(
                lambda: [(h[m.key], m.msg, m.stamp) for m in MessageSchedule.event_messages(list(events))]
            )
        data = np.asarray(block.data, dtype=np.float64)
        if data.ndim != 2 or data.shape[0] != len(CHANNELS):
            raise RecorderError(f"a sample block must have shape ({len(CHANNELS)}, n), not {data.shape}")
        if data.shape[1] == 0:
            return
        samples = self._samples
        self.recorder.write_deferred_serialized(lambda: self._messages(data, samples))
        self._samples += data.shape[1]

    def write_messages(self, messages: Sequence[Outgoing]) -> None:
        """Record messages the live rig published, as the very bytes it sent, in their order
        (written by the writer thread); ``~/signals`` messages count as recorded samples."""
        h = self._handles
        self.recorder.write_serialized_batch([(h[m.key], m.cdr, m.stamp) for m in messages if m.key in h])
        self._samples += sum(m.samples for m in messages)

    def _messages(self, data: np.ndarray, samples: int) -> list[tuple[Channel, bytes, int]]:
        """The messages of one block as CDR, cut at the ticks, in log-time order (writer thread)."""
        n = data.shape[1]
        first = round(float(data[INDEX["t"], 0]) / self._period)
        index = first + np.arange(n)
        cuts = [int(c) for c in np.flatnonzero(index % self.samples_per_message == 0) if c > 0]
        h = self._handles
        entries: list[tuple[Channel, bytes, int]] = []
        for a, b in zip([0, *cuts], [*cuts, n]):
            tick: list[tuple[Channel, bytes, int]] = []
            for offset in np.flatnonzero(index[a:b] % self.diagnostics_every == 0):
                col = a + int(offset)
                t = float(data[INDEX["t"], col])
                stamp = stamp_ns(t)
                diagnostics = Outgoing("diagnostics", self._diagnostics(t, samples + col), stamp)
                tick.append((h["diagnostics"], diagnostics.cdr, stamp))
            tick.extend((h[m.key], m.cdr, m.stamp) for m in self._schedule.messages(data[:, a:b], first + a))
            entries.extend(sorted(tick, key=lambda entry: entry[2]))  # stable: signals, clock last
        return entries

    def _diagnostics(self, t: float, samples: int) -> object:
        wall = time.perf_counter() - self._started
        simulated = samples * self._period
        return diagnostics_msg(
            t,
            OK,
            "batch recording",
            {
                "mode": "batch",
                "real_time_factor": simulated / wall if wall > 0.0 else 0.0,
                "samples_written": samples,
            },
        )

    def close(self) -> None:
        """Finish the file; safe to repeat."""
        self.recorder.close()

    def abort(self) -> None:
        """Stop without finishing (an ``atomic`` recording leaves no file)."""
        self.recorder.abort()

    def __enter__(self) -> RecorderSink:
        self.open()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc is not None and self.recorder.atomic:
            self.abort()
        else:
            self.close()
