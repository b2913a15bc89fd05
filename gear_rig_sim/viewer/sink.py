"""The Rerun viewer sink: time series and an animated 2D view of the gear pair.

``rerun`` is imported only inside this module, and only when a :class:`RerunSink` is made (and
numba only when the first block is reduced), so the rest of the package, :func:`parse_rerun_mode`
and ``gear-rig-sim --help`` run without them.

Modes (``--rerun MODE``, parsed by :func:`parse_rerun_mode`):

* ``spawn``: start a Rerun viewer process and stream to it;
* ``save:FILE.rrd``: write a recording file (open it later with ``rerun FILE.rrd``);
* ``connect`` or ``connect:URL``: stream to a running viewer or server
  (default ``rerun+http://127.0.0.1:9876/proxy``).

What is logged, on the duration timeline ``sim_time`` (simulated seconds):

* Time series under ``series/``: accelerometer (``accel/x|y|t|r``, m/s²), pressure angle (deg),
  contact ratio, mesh deformation (m), mesh stiffness (N/m), shaft speeds
  (``speed/pinion|gear``, rad/s). The 50 kHz samples are reduced to ``display_rate`` points
  per simulated second and series: buckets of ``2 / display_rate`` s each log their smallest
  and largest sample at their own times (min/max decimation), so peaks survive and every
  logged point is a simulator sample.
  Everything is sent with ``send_columns`` in batches: at most ``latency`` wall-clock seconds
  or ``max_batch`` simulated seconds apart, so a live rig sees its data a tenth of a second
  later and a fast batch run makes few, large batches.
* The gear pair under ``gears/pair/`` at ``frame_rate`` frames per simulated second: the
  wheels (involute outlines with base, addendum and root circles, logged once in the body
  frames) placed by a transform per frame (centre and θ), the operating pitch circles, the
  line of centres, the line of action with the pressure angle, the path of contact coloured
  by the contact state (mesh stiffness equal to k_u: two pairs; k_l: one pair) and the centre
  displacements drawn from the nominal centres as arrows magnified ``displacement_scale``
  times (the factor is in the view's name). The wheels themselves sit at their true
  (unmagnified) centres, so the teeth mesh as simulated.
"""

from __future__ import annotations

import math
import os
import queue
import shutil
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any

import numpy as np

from gear_rig_sim.errors import GearRigError
from gear_rig_sim.model.params import Parameters
from gear_rig_sim.model.signals import INDEX
from gear_rig_sim.viewer import gear_profile as gp

if TYPE_CHECKING:
    import rerun.blueprint as rrb

MODES = ("spawn", "save", "connect")
VIEWER_PORT = 9876
DEFAULT_URL = f"rerun+http://127.0.0.1:{VIEWER_PORT}/proxy"
TIMELINE = "sim_time"
APPLICATION_ID = "gear_rig_sim"

#: Default series rate: points per simulated second and series (min/max pairs of 1 ms buckets).
DEFAULT_DISPLAY_RATE = 2000.0
#: Default rate of the 2D view: frames per simulated second.
DEFAULT_FRAME_RATE = 60.0
#: Default batch limits: a round of ``send_columns`` goes out when this much wall-clock time has
#: passed since the last one (s) or this much simulated time is waiting (s), whichever is first.
DEFAULT_LATENCY = 0.1
DEFAULT_MAX_BATCH = 1.0
#: Batches that may wait for the sender thread before ``write`` waits for it.
QUEUE_BATCHES = 16
#: Default width of the time-series plots around the time cursor, s.
DEFAULT_PLOT_WINDOW = 0.2


class RerunModeError(GearRigError, ValueError):
    """A ``--rerun`` mode could not be parsed; the message names it and the valid forms."""


@dataclass(frozen=True)
class RerunMode:
    """Where the viewer sink sends its data: ``kind`` in :data:`MODES`, ``target`` a path or URL."""

    kind: str
    target: str | None = None

    def __str__(self) -> str:
        return self.kind if self.target is None else f"{self.kind}:{self.target}"


_FORMS = "spawn, save:FILE.rrd, connect or connect:URL (e.g. connect:rerun+http://127.0.0.1:9876/proxy)"


def spawn_viewer(port: int = VIEWER_PORT) -> None:
    """Start a Rerun viewer that listens on 127.0.0.1 only, unless one already listens there.

    ``rr.spawn`` would start it listening on every interface; the viewer's own ``--bind``
    keeps the stream on this machine.
    """
    with socket.socket() as probe:
        probe.settimeout(0.2)
        if probe.connect_ex(("127.0.0.1", port)) == 0:
            return
    search = os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")])
    exe = shutil.which("rerun", path=search)
    if exe is None:
        raise RerunModeError("--rerun spawn: no 'rerun' viewer executable found (it comes with rerun-sdk)")
    subprocess.Popen(
        [exe, "--bind", "127.0.0.1", "--port", str(port)],
        stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
    )


def parse_rerun_mode(text: str) -> RerunMode:
    """Parse ``spawn``, ``save:FILE.rrd``, ``connect`` or ``connect:URL``.

    Raises:
        RerunModeError: an unknown mode, a missing or non-``.rrd`` file, or a URL that is not
            ``rerun://``, ``rerun+http://`` or ``rerun+https://``.
    """
    raw = text.strip()
    kind, sep, target = raw.partition(":")
    kind = kind.lower()
    if kind == "spawn" and not sep:
        return RerunMode("spawn")
    if kind == "save":
        path = target.strip()
        if not path:
            raise RerunModeError(f"--rerun {raw!r}: save needs a file name, as in save:run.rrd")
        if Path(path).suffix.lower() != ".rrd":
            raise RerunModeError(f"--rerun {raw!r}: the recording file must end in .rrd (got {path!r})")
        return RerunMode("save", path)
    if kind == "connect":
        url = target.strip()
        if not sep or not url:
            return RerunMode("connect", DEFAULT_URL)
        if not url.startswith(("rerun://", "rerun+http://", "rerun+https://")):
            raise RerunModeError(
                f"--rerun {raw!r}: the URL must start with rerun+http://, rerun+https:// or rerun:// "
                f"(e.g. {DEFAULT_URL})"
            )
        return RerunMode("connect", url)
    raise RerunModeError(f"--rerun {raw!r}: unknown mode; valid modes: {_FORMS}")


def rerun_mode_type(text: str) -> RerunMode:
    """:func:`parse_rerun_mode` for ``argparse`` ``type=``: errors become ``ArgumentTypeError``."""
    import argparse

    try:
        return parse_rerun_mode(text)
    except RerunModeError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


@dataclass(frozen=True)
class SeriesSpec:
    """One logged time series: entity path, source channel, display name, unit, scale, colour."""

    entity: str
    channel: str
    name: str
    unit: str
    color: tuple[int, int, int]
    scale: float = 1.0


#: The time series, in the order of the plots.
SERIES: tuple[SeriesSpec, ...] = (
    SeriesSpec("series/accel/x", "accel_x", "a_x (fixed frame)", "m/s²", (31, 119, 180)),
    SeriesSpec("series/accel/y", "accel_y", "a_y (fixed frame)", "m/s²", (255, 127, 14)),
    SeriesSpec("series/accel/t", "accel_t", "a_t (tangential)", "m/s²", (44, 160, 44)),
    SeriesSpec("series/accel/r", "accel_r", "a_r (radial)", "m/s²", (214, 39, 40)),
    SeriesSpec("series/pressure_angle", "pressure_angle", "pressure angle α", "deg", (148, 103, 189), 180.0 / math.pi),
    SeriesSpec("series/contact_ratio", "contact_ratio", "contact ratio m_p", "", (140, 86, 75)),
    SeriesSpec("series/mesh_deformation", "mesh_deformation", "mesh deformation δ", "m", (227, 119, 194)),
    SeriesSpec("series/mesh_stiffness", "mesh_stiffness", "mesh stiffness k_m", "N/m", (127, 127, 127)),
    SeriesSpec("series/speed/pinion", "dtheta1", "pinion dθ1/dt", "rad/s", (70, 130, 180)),
    SeriesSpec("series/speed/gear", "dtheta2", "gear dθ2/dt", "rad/s", (230, 140, 40)),
)

_SERIES_ROWS = np.array([INDEX[spec.channel] for spec in SERIES])

#: Entity paths of the 2D view (under ``gears/``).
SCENE = "gears/pair"
PINION = f"{SCENE}/pinion"
GEAR = f"{SCENE}/gear"
STATUS = f"{SCENE}/status"

_PINION_COLOR = (70, 130, 180)
_GEAR_COLOR = (230, 140, 40)
_CIRCLE_COLOR = (95, 95, 100)
_ACTION_COLOR = (60, 170, 90)
#: Colours of the path of contact: two pairs in contact (k_u), one pair (k_l).
TWO_PAIR_COLOR = (220, 50, 50)
ONE_PAIR_COLOR = (240, 200, 40)
_FAULT_COLOR = (255, 70, 70)

#: Contact states shown in the 2D view (:func:`contact_states`), their text and colour.
TWO_PAIRS, ONE_PAIR, SEPARATED, BACK_FLANK = 0, 1, 2, 3
STATE_TEXT = ("two pairs in contact", "one pair in contact", "teeth apart (backlash)", "back flanks in contact")
STATE_COLORS = (TWO_PAIR_COLOR, ONE_PAIR_COLOR, (150, 150, 150), (80, 160, 255))


def contact_states(params: Parameters, samples: np.ndarray) -> np.ndarray:
    """Per sample (columns of ``samples``): :data:`TWO_PAIRS` where the mesh stiffness is nearer
    k_u than k_l, else :data:`ONE_PAIR`; :data:`SEPARATED` and :data:`BACK_FLANK` where the
    ``contact_state`` channel (backlash) says 0 or -1."""
    k_l, k_u = params.mesh.stiffness_one_pair, params.mesh.stiffness_two_pair
    stiffness = samples[INDEX["mesh_stiffness"]]
    states = np.where(np.abs(stiffness - k_u) < np.abs(stiffness - k_l), TWO_PAIRS, ONE_PAIR)
    if "contact_state" in INDEX:
        flank = samples[INDEX["contact_state"]]
        states = np.where(flank == 0.0, SEPARATED, np.where(flank < 0.0, BACK_FLANK, states))
    return states
_DISPLACEMENT_COLOR = (200, 60, 200)


def rgba_u32(rgb: tuple[int, int, int]) -> int:
    """An opaque colour as Rerun stores it (0xRRGGBBAA)."""
    r, g, b = rgb
    return (r << 24) | (g << 16) | (b << 8) | 0xFF


def nice_scale(target: float) -> float:
    """The largest of 1, 2, 5 × 10^k not above ``target`` (at least 1)."""
    if not math.isfinite(target) or target <= 1.0:
        return 1.0
    exponent = math.floor(math.log10(target))
    for mantissa in (5.0, 2.0, 1.0):
        value = mantissa * 10.0**exponent
        if value <= target:
            return value
    return 10.0**exponent


def default_displacement_scale(params: Parameters) -> float:
    """Magnification that draws the loaded steady bearing displacement at about 0.15 d.

    Steady state (paper eqs. 33, 36 with constant speed): the drive torque M goes into the
    torsional dampers, ``ω1 = M / (c_t1 + c_t2 (R1/R2)²)``, and the mesh carries the gear's share,
    ``F = c_t2 ω2 / R2``; the bearing then gives ``F / k``. Without torsional damping F = M / R1.
    """
    p, g = params.pinion, params.gear
    torque = abs(params.load.drive_torque)
    ratio = p.base_radius / g.base_radius
    damping = p.torsional_damping + g.torsional_damping * ratio * ratio
    if damping > 0.0:
        force = g.torsional_damping * (torque / damping) * ratio / g.base_radius
    else:
        force = torque / p.base_radius
    displacement = force / min(p.bearing_stiffness, g.bearing_stiffness)
    if displacement <= 0.0:
        return 20.0
    return nice_scale(0.15 * params.mesh.center_distance / displacement)


def _block_array(block: Any) -> np.ndarray:
    data = getattr(block, "data", block)
    array = np.asarray(data, dtype=np.float64)
    if array.ndim != 2 or array.shape[0] < len(INDEX):
        raise ValueError(f"a sample block must have shape ({len(INDEX)}, n); got {array.shape}")
    return array


def _nanoseconds(t: np.ndarray) -> np.ndarray:
    """Seconds to integer nanoseconds (rounded, not truncated) as timedelta64[ns]."""
    return np.rint(t * 1e9).astype(np.int64).astype("timedelta64[ns]")


def _extrema_loops(data, rows, bucket, used, index, keep):  # type: ignore[no-untyped-def]
    """One pass per row: index[r, b] = (first, second) of bucket b's argmin and argmax.

    Compiled with the project's numba flags on first use (:func:`_extrema_kernel`).
    """
    for r in range(rows.shape[0]):
        row = rows[r]
        for b in range(index.shape[1]):
            start = b * bucket
            stop = min(start + bucket, used)
            lo = start
            hi = start
            low = data[row, start]
            high = low
            for i in range(start + 1, stop):
                value = data[row, i]
                if value < low:
                    low = value
                    lo = i
                elif value > high:
                    high = value
                    hi = i
            index[r, b, 0] = min(lo, hi)
            index[r, b, 1] = max(lo, hi)
            keep[r, b, 0] = True
            keep[r, b, 1] = lo != hi
    return 0


_compiled: list[Any] = []


def _extrema_kernel() -> Any:
    """The compiled :func:`_extrema_loops` (numba is imported here, not with the module)."""
    if not _compiled:
        from gear_rig_sim.model._jit import kernel

        _compiled.append(kernel(_extrema_loops))
    return _compiled[0]


def bucket_extrema(
    data: np.ndarray, rows: np.ndarray, bucket: int, used: int | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Min/max decimation: per row and bucket, the indices of the smallest and largest sample.

    Args:
        data: shape (channels, n), float64.
        rows: the channel rows to reduce.
        bucket: samples per bucket (1: every sample); the last bucket may be shorter.
        used: reduce the first ``used`` samples only (default all).

    Returns:
        ``index`` of shape (len(rows), buckets, 2), time-ordered (earlier of the two first), and
        ``keep`` of the same shape, False for the second index where it repeats the first (a
        constant bucket). NaN samples are never picked unless a bucket starts with one.
    """
    n = data.shape[1] if used is None else used
    buckets = -(-n // bucket)
    index = np.empty((rows.shape[0], buckets, 2), dtype=np.int64)
    keep = np.empty((rows.shape[0], buckets, 2), dtype=np.bool_)
    if buckets:
        _extrema_kernel()(np.asarray(data, dtype=np.float64), rows.astype(np.int64), int(bucket), int(n), index, keep)
    return index, keep


def blueprint(params: Parameters, displacement_scale: float, plot_window: float = DEFAULT_PLOT_WINDOW) -> rrb.Blueprint:
    """The default layout: the gear pair and a close-up of the mesh zone over the accelerometer
    on the left; pressure angle, contact ratio, mesh deformation and stiffness, speeds on the right."""
    import rerun.blueprint as rrb

    d = params.mesh.center_distance
    a1, a2 = params.pinion.addendum_radius, params.gear.addendum_radius
    margin = 0.15 * a2
    window = rrb.VisibleTimeRange(
        TIMELINE,
        start=rrb.TimeRangeBoundary.cursor_relative(seconds=-plot_window),
        end=rrb.TimeRangeBoundary.cursor_relative(),
    )

    def plot(name: str, origin: str) -> rrb.TimeSeriesView:
        return rrb.TimeSeriesView(
            origin=origin, name=name, time_ranges=window, plot_legend=rrb.PlotLegend(visible=True)
        )

    # The view's frame has y down (the scene flips it), so "above the gears" is negative y here.
    gears = rrb.Spatial2DView(
        origin="gears",
        name=f"Gear pair (m) · centre displacement ×{displacement_scale:g}",
        visual_bounds=rrb.VisualBounds2D(
            x_range=[-a1 - margin, d + a2 + margin], y_range=[-a2 - 2.5 * margin, a2 + margin]
        ),
        background=(24, 24, 28),
    )
    pitch = d * params.pinion.base_radius / (params.pinion.base_radius + params.gear.base_radius)
    zoom = 2.2 * (a1 - params.pinion.base_radius) + 0.004
    mesh = rrb.Spatial2DView(
        origin="gears",
        name="Mesh zone: line of action, path of contact (m)",
        visual_bounds=rrb.VisualBounds2D(x_range=[pitch - zoom, pitch + zoom], y_range=[-0.8 * zoom, 0.8 * zoom]),
        background=(24, 24, 28),
    )
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Horizontal(gears, mesh, column_shares=[3, 2]),
                plot("Accelerometer at the sensor radius (m/s²)", "series/accel"),
                row_shares=[3, 2],
            ),
            rrb.Vertical(
                plot("Pressure angle α (deg)", "series/pressure_angle"),
                plot("Contact ratio m_p (–)", "series/contact_ratio"),
                plot("Mesh deformation δ (m)", "series/mesh_deformation"),
                plot("Mesh stiffness k_m (N/m)", "series/mesh_stiffness"),
                plot("Shaft speeds (rad/s)", "series/speed"),
            ),
            column_shares=[3, 2],
        ),
        rrb.BlueprintPanel(expanded=False),
        rrb.SelectionPanel(expanded=False),
        rrb.TimePanel(timeline=TIMELINE, state="collapsed"),
    )


class RerunSink:
    """Logs sample blocks to Rerun: decimated time series and the animated gear pair.

    Args:
        params: the run's parameters (geometry, k_l and k_u, sample rate).
        mode: a :class:`RerunMode` or its text (see :func:`parse_rerun_mode`).
        display_rate: points per simulated second of each time series, Hz: buckets of
            ``2 / display_rate`` s give their smallest and largest sample (one if they are the
            same); at or above half the sample rate every sample is logged.
        frame_rate: frames of the 2D view per simulated second, Hz.
        displacement_scale: magnification of the centre-displacement arrows (default:
            :func:`default_displacement_scale`).
        latency: longest wall-clock time between batches, s.
        max_batch: most simulated time gathered into one batch, s.
        plot_window: width of the time-series plots behind the time cursor, s.
        recording_name: shown in the viewer's recording list.
        recording_id: Rerun recording id (default: a fresh one).
        background: convert and send the batches in a thread of the sink (the numba
            simulator releases the GIL, so stepping and logging overlap); ``write`` then only
            reduces the block, and waits only when :data:`QUEUE_BATCHES` batches are queued.
    """

    def __init__(
        self,
        params: Parameters,
        mode: RerunMode | str,
        *,
        display_rate: float = DEFAULT_DISPLAY_RATE,
        frame_rate: float = DEFAULT_FRAME_RATE,
        displacement_scale: float | None = None,
        latency: float = DEFAULT_LATENCY,
        max_batch: float = DEFAULT_MAX_BATCH,
        plot_window: float = DEFAULT_PLOT_WINDOW,
        recording_name: str | None = None,
        recording_id: str | None = None,
        background: bool = True,
    ) -> None:
        checked = (
            ("display_rate", display_rate), ("frame_rate", frame_rate), ("latency", latency), ("max_batch", max_batch)
        )
        for name, value in checked:
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be positive and finite (got {value!r})")
        self.mode = parse_rerun_mode(mode) if isinstance(mode, str) else mode
        self.params = params
        self.geometry = gp.pair_geometry(params)
        self.frame_rate = float(frame_rate)
        self.latency = float(latency)
        self.max_batch = float(max_batch)
        self.display_rate = float(display_rate)
        #: Samples per min/max bucket of the time series (two points per bucket).
        self.bucket = max(1, int(round(2.0 * params.output.sample_rate / display_rate)))
        if self.bucket == 2:
            self.bucket = 1  # a min/max pair of two samples is both samples
        self.displacement_scale = (
            default_displacement_scale(params) if displacement_scale is None else float(displacement_scale)
        )
        self.samples_in = 0  #: samples received
        self.points_out = 0  #: scalar points logged (all series)
        self.frames_out = 0  #: frames of the 2D view logged
        self._carry: np.ndarray | None = None  # samples of an unfinished min/max bucket
        self._series: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []  # reduced (t, value, keep)
        self._frames: list[np.ndarray] = []
        self._waiting = 0  # samples reduced since the last batch
        self._last_frame = -1
        self._closed = False
        self._last_send = time.monotonic()
        self._error: Exception | None = None
        self._queue: queue.Queue[Any] | None = queue.Queue(maxsize=QUEUE_BATCHES) if background else None
        self._thread: threading.Thread | None = None

        import rerun as rr

        self._rr = rr
        self._rec = rr.RecordingStream(APPLICATION_ID, recording_id=recording_id)
        layout = blueprint(params, self.displacement_scale, plot_window)
        kind = self.mode.kind
        if kind == "save":
            assert self.mode.target is not None
            Path(self.mode.target).parent.mkdir(parents=True, exist_ok=True)
            self._rec.save(self.mode.target, default_blueprint=layout)
        elif kind == "spawn":
            spawn_viewer()
            self._rec.connect_grpc(DEFAULT_URL, default_blueprint=layout)
        elif kind == "connect":
            self._rec.connect_grpc(self.mode.target or DEFAULT_URL, default_blueprint=layout)
        else:
            raise RerunModeError(f"unknown rerun mode {kind!r}; valid modes: {_FORMS}")
        self._rec.send_recording_name(recording_name or f"gear_rig_sim ({params.model} model)")
        self._log_static()
        if self._queue is not None:
            self._thread = threading.Thread(target=self._worker, name="rerun-sink", daemon=True)
            self._thread.start()

    # ------------------------------------------------------------------ static scene
    def _log_static(self) -> None:
        rr, rec, geo = self._rr, self._rec, self.geometry
        for spec in SERIES:
            label = f"{spec.name} ({spec.unit})" if spec.unit else spec.name
            rec.log(spec.entity, rr.SeriesLines(names=label, colors=[spec.color], widths=1.5), static=True)
        # The view's frame has y down; this flips it so that y (and counter-clockwise) point up.
        rec.log(SCENE, rr.Transform3D(mat3x3=np.diag([1.0, -1.0, 1.0])), static=True)
        thin = rr.Radius.ui_points(0.75)
        for path, wheel, color in ((PINION, geo.pinion, _PINION_COLOR), (GEAR, geo.gear, _GEAR_COLOR)):
            rec.log(
                f"{path}/outline",
                rr.LineStrips2D(
                    [gp.wheel_outline(wheel)], colors=[color], radii=rr.Radius.ui_points(1.5), draw_order=30.0
                ),
                static=True,
            )
            circles = [gp.circle(r) for r in (wheel.base_radius, wheel.addendum_radius, wheel.root_radius)]
            rec.log(
                f"{path}/circles",
                rr.LineStrips2D(circles, colors=[_CIRCLE_COLOR], radii=rr.Radius.ui_points(0.5), draw_order=10.0),
                static=True,
            )
            rec.log(
                f"{path}/pitch_circle",
                rr.Ellipses2D.from_fields(colors=[(200, 200, 200)], line_radii=thin, draw_order=11.0),
                static=True,
            )
            marker = wheel.addendum_radius * 0.12
            rec.log(
                f"{path}/hub",
                rr.LineStrips2D(
                    [[[-marker, 0.0], [marker, 0.0]], [[0.0, -marker], [0.0, marker]], gp.circle(marker * 0.6, 24)],
                    colors=[color],
                    radii=thin,
                ),
                static=True,
            )
        self._log_fault()
        d = self.geometry.center_distance
        rec.log(
            f"{SCENE}/nominal_centres",
            rr.Points2D(
                [[0.0, 0.0], [d, 0.0]], colors=[(255, 255, 255)], radii=rr.Radius.ui_points(2.5), labels=["O1", "O2"]
            ),
            static=True,
        )
        rec.log(
            f"{SCENE}/displacement",
            rr.Arrows2D.from_fields(colors=[_DISPLACEMENT_COLOR], radii=rr.Radius.ui_points(1.5), draw_order=40.0),
            static=True,
        )
        rec.log(
            f"{SCENE}/line_of_centres", rr.LineStrips2D.from_fields(colors=[(120, 120, 120)], radii=thin), static=True
        )
        rec.log(
            f"{SCENE}/line_of_action",
            rr.LineStrips2D.from_fields(colors=[_ACTION_COLOR], radii=rr.Radius.ui_points(1.25), draw_order=20.0),
            static=True,
        )
        rec.log(
            f"{SCENE}/pressure_angle",
            rr.LineStrips2D.from_fields(colors=[_ACTION_COLOR], radii=thin, draw_order=21.0),
            static=True,
        )
        rec.log(
            f"{SCENE}/path_of_contact",
            rr.LineStrips2D.from_fields(radii=rr.Radius.ui_points(3.0), draw_order=25.0),
            static=True,
        )
        rec.log(
            f"{SCENE}/pitch_point",
            rr.Points2D.from_fields(
                colors=[(255, 255, 255)], radii=rr.Radius.ui_points(2.5), labels=["P"], draw_order=26.0
            ),
            static=True,
        )
        above = 1.3 * self.geometry.gear.addendum_radius
        rec.log(
            STATUS,
            rr.Points2D.from_fields(positions=[[0.5 * d, above]], radii=rr.Radius.ui_points(4.0), show_labels=True),
            static=True,
        )

    def _log_fault(self) -> None:
        """The faulty tooth (``fault.*``), outlined in red in its wheel's body frame."""
        fault = self.params.fault
        if fault.type == "none":
            return
        rr, geo = self._rr, self.geometry
        pinion_angle, gear_angle = gp.model_tooth_angles(geo, fault.tooth)
        wheel, path, angle = (
            (geo.pinion, PINION, pinion_angle) if fault.wheel == "pinion" else (geo.gear, GEAR, gear_angle)
        )
        tooth = gp.tooth_outline(wheel)
        radius, polar = tooth[:, 0], tooth[:, 1] + angle
        outline = np.column_stack((radius * np.cos(polar), radius * np.sin(polar)))
        if fault.type == "pitting":
            detail = f"{fault.profile_error * 1e6:.0f} µm profile error"
        else:
            detail = f"severity {fault.severity:.0%}"
        self._rec.log(
            f"{path}/fault",
            rr.LineStrips2D(
                [outline],
                colors=[_FAULT_COLOR],
                radii=rr.Radius.ui_points(2.5),
                labels=[f"{fault.type}: {fault.wheel} tooth {fault.tooth}, {detail}"],
                draw_order=35.0,
            ),
            static=True,
        )

    # ------------------------------------------------------------------ streaming
    def write(self, block: Any, torque: float | None = None) -> None:
        """Take one sample block (a ``SampleBlock`` or an array (channels, n)); logs in batches
        (``torque``, the drive torque of the block, is not shown: the viewer plots speeds).

        The block is reduced at once (frame samples picked, min/max buckets found); only the
        reduced points wait for the next batch.
        """
        if self._closed:
            raise GearRigError("the Rerun sink is closed")
        data = _block_array(block)
        n = data.shape[1]
        if n == 0:
            return
        self.samples_in += n
        self._pick_frames(data)
        if self._carry is not None:
            need = self.bucket - self._carry.shape[1]
            head = np.concatenate((self._carry, data[:, :need]), axis=1)
            self._carry = None
            if head.shape[1] < self.bucket:
                self._carry = head
                return self._maybe_send()
            self._reduce(head, final=False)
            data = data[:, need:]
        used = self._reduce(data, final=False)
        if used < data.shape[1]:
            self._carry = data[:, used:].copy()
        self._maybe_send()

    def flush(self) -> None:
        """Send what has been reduced and wait until Rerun has it (a partial min/max bucket waits
        for its remaining samples)."""
        if self._closed:
            return
        self._send()
        if self._queue is not None:
            self._queue.join()
            self._raise_worker_error()
        self._rec.flush()

    def close(self) -> None:
        """Send everything left, including a partial bucket, and finish the recording; safe to call twice."""
        if self._closed:
            return
        self._closed = True
        try:
            if self._carry is not None:
                self._reduce(self._carry, final=True)
                self._carry = None
            self._send()
        finally:
            if self._queue is not None and self._thread is not None:
                self._queue.put(None)
                self._thread.join()
            self._rec.flush()
            self._rec.disconnect()
        self._raise_worker_error()

    def __enter__(self) -> RerunSink:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()

    def _reduce(self, data: np.ndarray, final: bool) -> int:
        """Min/max-reduce the whole buckets of ``data`` (all of it when ``final``); samples used."""
        n = data.shape[1]
        used = n if final else (n // self.bucket) * self.bucket
        if used == 0:
            return 0
        index, keep = bucket_extrema(data, _SERIES_ROWS, self.bucket, used)
        picked = data[_SERIES_ROWS[:, None, None], index]
        self._series.append((data[INDEX["t"]][index], picked, keep))
        self._waiting += used
        return int(used)

    def frame_indices(self, t: np.ndarray) -> np.ndarray:
        """Indices of the samples that start a new frame (frame k at t ≥ k / frame_rate)."""
        frame = np.floor(t * self.frame_rate + 1e-9).astype(np.int64)
        previous = np.concatenate(([self._last_frame], frame[:-1]))
        picked = np.flatnonzero(frame > previous)
        if picked.size:
            self._last_frame = int(frame[-1])
        return picked

    def _pick_frames(self, data: np.ndarray) -> None:
        picked = self.frame_indices(data[INDEX["t"]])
        if picked.size:
            self._frames.append(data[:, picked])

    def _maybe_send(self) -> None:
        waited = time.monotonic() - self._last_send
        if self._waiting * self.params.sample_period >= self.max_batch or waited >= self.latency:
            self._send()

    def _send(self) -> None:
        """Hand every waiting series point and frame to the sender as one batch."""
        self._last_send = time.monotonic()
        self._waiting = 0
        if not self._series and not self._frames:
            return
        batch = (self._series, self._frames)
        self._series, self._frames = [], []
        if self._queue is None:
            self._send_batch(*batch)
        else:
            self._raise_worker_error()
            self._queue.put(batch)

    def _worker(self) -> None:
        assert self._queue is not None
        while True:
            batch = self._queue.get()
            try:
                if batch is None:
                    return
                if self._error is None:
                    self._send_batch(*batch)
            except Exception as exc:  # noqa: BLE001 - handed to the caller's thread by _raise_worker_error
                self._error = exc
            finally:
                self._queue.task_done()

    def _raise_worker_error(self) -> None:
        if self._error is not None:
            error, self._error = self._error, None
            raise GearRigError(f"the Rerun sink failed to send: {error}") from error

    def _send_batch(self, series: list[tuple[np.ndarray, np.ndarray, np.ndarray]], frames: list[np.ndarray]) -> None:
        """One batch of ``send_columns``: the series points, then the frames."""
        rr, rec = self._rr, self._rec
        if series:
            t_all, v_all, keep_all = (
                (np.concatenate([p[i] for p in series], axis=1) for i in range(3)) if len(series) > 1 else series[0]
            )
            for k, spec in enumerate(SERIES):
                keep = keep_all[k]
                t = t_all[k][keep]
                values = v_all[k][keep]
                rec.send_columns(
                    spec.entity,
                    indexes=[rr.TimeColumn(TIMELINE, duration=_nanoseconds(t))],
                    columns=rr.Scalars.columns(scalars=values if spec.scale == 1.0 else values * spec.scale),
                )
                self.points_out += int(t.size)
        if frames:
            picked = np.concatenate(frames, axis=1) if len(frames) > 1 else frames[0]
            self._log_frames(picked)
            self.frames_out += int(picked.shape[1])

    def _log_frames(self, s: np.ndarray) -> None:
        rr, rec, geo = self._rr, self._rec, self.geometry
        n = s.shape[1]
        d = geo.center_distance
        times = [rr.TimeColumn(TIMELINE, duration=_nanoseconds(s[INDEX["t"]]))]
        c1 = np.column_stack((s[INDEX["x1"]], s[INDEX["y1"]]))
        c2 = np.column_stack((d + s[INDEX["x2"]], s[INDEX["y2"]]))
        zeros = np.zeros((n, 1))
        for path, centre, theta in ((PINION, c1, s[INDEX["theta1"]]), (GEAR, c2, s[INDEX["theta2"]])):
            # θ grows without bound; the float32 angle of the viewer only needs it modulo 2π.
            half = 0.5 * np.remainder(theta, 2.0 * math.pi)
            quaternion = np.column_stack((zeros, zeros, np.sin(half), np.cos(half)))
            rec.send_columns(
                path,
                indexes=times,
                columns=rr.Transform3D.columns(translation=np.hstack((centre, zeros)), quaternion=quaternion),
            )
        lines = gp.mesh_lines(geo, c1, c2, pressure_angle=s[INDEX["pressure_angle"]])
        r1, r2 = geo.pitch_radii(lines.center_distance)
        for path, radius in ((PINION, r1), (GEAR, r2)):
            rec.send_columns(
                f"{path}/pitch_circle",
                indexes=times,
                columns=rr.Ellipses2D.columns(half_sizes=np.column_stack((radius, radius))),
            )
        rec.send_columns(
            f"{SCENE}/line_of_centres", indexes=times,
            columns=rr.LineStrips2D.columns(strips=np.stack((c1, c2), axis=1)),
        )
        rec.send_columns(
            f"{SCENE}/line_of_action",
            indexes=times,
            columns=rr.LineStrips2D.columns(strips=np.stack((lines.tangent_pinion, lines.tangent_gear), axis=1)),
        )
        rec.send_columns(
            f"{SCENE}/pressure_angle",
            indexes=times,
            columns=rr.LineStrips2D.columns(strips=self._angle_marks(lines)).partition(np.full(n, 2)),
        )
        states = contact_states(self.params, s)
        ratio = s[INDEX["contact_ratio"]]
        colors = np.array([STATE_COLORS[k] for k in states], dtype=np.uint8)
        rec.send_columns(
            f"{SCENE}/path_of_contact",
            indexes=times,
            columns=rr.LineStrips2D.columns(
                strips=np.stack((lines.contact_start, lines.contact_end), axis=1), colors=colors
            ),
        )
        scale = f"×{self.displacement_scale:g}"
        labels = [
            f"{STATE_TEXT[k]} · m_p = {m:.3f} · α = {math.degrees(a):.2f}° · centre displacement {scale}"
            for k, m, a in zip(states, ratio, lines.pressure_angle)
        ]
        rec.send_columns(STATUS, indexes=times, columns=rr.Points2D.columns(colors=colors, labels=labels))
        rec.send_columns(
            f"{SCENE}/pitch_point", indexes=times, columns=rr.Points2D.columns(positions=lines.pitch_point)
        )
        nominal = np.array([[0.0, 0.0], [d, 0.0]])
        vectors = self.displacement_scale * np.stack((c1, c2 - nominal[1]), axis=1).reshape(2 * n, 2)
        rec.send_columns(
            f"{SCENE}/displacement",
            indexes=times,
            columns=rr.Arrows2D.columns(origins=np.tile(nominal, (n, 1)), vectors=vectors).partition(np.full(n, 2)),
        )

    def _angle_marks(self, lines: gp.MeshLines) -> np.ndarray:
        """Per frame two strips of 12 points: the pitch-circle tangent at P and an arc from it to
        the line of action (the pressure angle); shape (2 n, 12, 2), m."""
        size = 1.5 * self.geometry.module
        normal = lines.position_angle + 0.5 * math.pi  # direction of the common tangent at P
        along = np.linspace(-size, size, 12)
        direction = np.stack((np.cos(normal), np.sin(normal)), axis=1)
        tangent = lines.pitch_point[:, None, :] + along[None, :, None] * direction[:, None, :]
        sweep = normal[:, None] - lines.pressure_angle[:, None] * np.linspace(0.0, 1.0, 12)[None, :]
        arc = lines.pitch_point[:, None, :] + 0.8 * size * np.stack((np.cos(sweep), np.sin(sweep)), axis=2)
        return np.stack((tangent, arc), axis=1).reshape(-1, 12, 2)


def read_rrd(path: str | Path) -> dict[str, dict[str, Sequence[Any]]]:
    """Read a recording back through Rerun's own reader: entity → column name → values.

    Every non-static chunk of the first recording is converted to Arrow; columns of one entity
    are concatenated over its chunks (each chunk of an entity carries the same components, as
    this sink logs them), sorted by ``sim_time`` (nanoseconds as int).
    """
    from rerun.chunk import RrdReader

    out: dict[str, dict[str, list[Any]]] = {}
    for chunk in RrdReader(str(path)).stream():
        if chunk.is_static or TIMELINE not in chunk.timeline_names:
            continue
        table = chunk.to_record_batch()
        columns = out.setdefault(chunk.entity_path.lstrip("/"), {})
        for name in table.schema.names:
            if name == "rerun.controls.RowId" or name == "log_time":
                continue
            values = table.column(name)
            if name == TIMELINE:
                columns.setdefault(name, []).extend(values.cast("int64").to_pylist())
            else:
                columns.setdefault(name, []).extend(values.to_pylist())
    for columns in out.values():
        order = np.argsort(np.asarray(columns[TIMELINE]), kind="stable")
        for name in list(columns):
            columns[name] = [columns[name][i] for i in order]
    return out  # type: ignore[return-value]


__all__ = [
    "DEFAULT_DISPLAY_RATE",
    "DEFAULT_FRAME_RATE",
    "DEFAULT_LATENCY",
    "DEFAULT_MAX_BATCH",
    "MODES",
    "SERIES",
    "TIMELINE",
    "RerunMode",
    "RerunModeError",
    "RerunSink",
    "SeriesSpec",
    "blueprint",
    "bucket_extrema",
    "contact_states",
    "default_displacement_scale",
    "nice_scale",
    "parse_rerun_mode",
    "read_rrd",
    "rerun_mode_type",
    "rgba_u32",
]
