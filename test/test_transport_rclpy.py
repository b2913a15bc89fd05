"""The ``rclpy`` side, as far as a machine without ROS 2 allows.

- Its message conversion (:mod:`gear_rig_sim.transport.ros_convert`) is run against stand-ins
  that behave like rosidl's generated classes (``get_fields_and_field_types``, typed setters).
- Its calls are type-checked by mypy against rclpy's own Python sources (the
  ``rclpy-intellisense`` package), made visible to mypy through ``MYPYPATH``.
"""

from __future__ import annotations

import array
import importlib.util
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import pytest

from gear_rig_sim import messages as m
from gear_rig_sim.signals import N_CHANNELS
from gear_rig_sim.transport.ros_convert import from_ros, to_ros

ROOT = Path(__file__).resolve().parents[1]

#: rosidl's field type strings of the generated Python classes.
FIELD_TYPES: dict[str, dict[str, str]] = {
    "builtin_interfaces/msg/Time": {"sec": "int32", "nanosec": "uint32"},
    "std_msgs/msg/Header": {"stamp": "builtin_interfaces/Time", "frame_id": "string"},
    "std_msgs/msg/Float64": {"data": "double"},
    "std_msgs/msg/MultiArrayDimension": {"label": "string", "size": "uint32", "stride": "uint32"},
    "std_msgs/msg/MultiArrayLayout": {"dim": "sequence<std_msgs/MultiArrayDimension>", "data_offset": "uint32"},
    "std_msgs/msg/Float64MultiArray": {"layout": "std_msgs/MultiArrayLayout", "data": "sequence<double>"},
    "geometry_msgs/msg/Quaternion": {"x": "double", "y": "double", "z": "double", "w": "double"},
    "geometry_msgs/msg/Vector3": {"x": "double", "y": "double", "z": "double"},
    "sensor_msgs/msg/Imu": {
        "header": "std_msgs/Header",
        "orientation": "geometry_msgs/Quaternion",
        "orientation_covariance": "double[9]",
        "angular_velocity": "geometry_msgs/Vector3",
        "angular_velocity_covariance": "double[9]",
        "linear_acceleration": "geometry_msgs/Vector3",
        "linear_acceleration_covariance": "double[9]",
    },
    "sensor_msgs/msg/JointState": {
        "header": "std_msgs/Header",
        "name": "sequence<string>",
        "position": "sequence<double>",
        "velocity": "sequence<double>",
        "effort": "sequence<double>",
    },
    "rosgraph_msgs/msg/Clock": {"clock": "builtin_interfaces/Time"},
    "diagnostic_msgs/msg/KeyValue": {"key": "string", "value": "string"},
    "diagnostic_msgs/msg/DiagnosticStatus": {
        "level": "octet",
        "name": "string",
        "message": "string",
        "hardware_id": "string",
        "values": "sequence<diagnostic_msgs/KeyValue>",
    },
    "diagnostic_msgs/msg/DiagnosticArray": {
        "header": "std_msgs/Header",
        "status": "sequence<diagnostic_msgs/DiagnosticStatus>",
    },
}


def _check(field_type: str, value: Any) -> None:
    """What rosidl's generated setters insist on (a subset that matters here)."""
    if field_type == "octet":
        assert isinstance(value, bytes) and len(value) == 1
    elif field_type == "double":
        assert type(value) is float
    elif field_type in ("int32", "uint32"):
        assert type(value) is int
    elif field_type == "string":
        assert type(value) is str
    elif field_type == "double[9]":
        assert isinstance(value, np.ndarray) and value.dtype == np.float64 and value.shape == (9,)
    elif field_type == "sequence<double>":
        assert isinstance(value, array.array) and value.typecode == "d"
    elif field_type == "sequence<string>":
        assert all(type(v) is str for v in value)
    elif field_type.startswith("sequence<"):
        assert isinstance(value, list)
    else:
        assert hasattr(value, "get_fields_and_field_types"), field_type


def _fake_class(msgtype: str) -> type:
    fields = FIELD_TYPES[msgtype]

    class Fake:
        _types: ClassVar[dict[str, str]] = fields
        typename: ClassVar[str] = msgtype

        @classmethod
        def get_fields_and_field_types(cls) -> dict[str, str]:
            return dict(cls._types)

        def __setattr__(self, name: str, value: Any) -> None:
            assert name in self._types, name
            _check(self._types[name], value)
            object.__setattr__(self, name, value)

    return Fake


def _resolve(msgtype: str) -> Any:
    return _fake_class(msgtype)


def _messages() -> dict[str, Any]:
    block = np.random.default_rng(1).normal(size=(N_CHANNELS, 6))
    quantities = m.quantity_messages(block, 3, 45.0, 0.0282)
    return {
        "std_msgs/msg/Float64MultiArray": m.signals_msg(block),
        "std_msgs/msg/Float64": quantities["pressure_angle"],
        "sensor_msgs/msg/Imu": quantities["accel"],
        "sensor_msgs/msg/JointState": quantities["joint_states"],
        "rosgraph_msgs/msg/Clock": m.clock_msg(2.5),
        "diagnostic_msgs/msg/DiagnosticArray": m.diagnostics_msg(2.5, m.WARN, "x", {"lag": 0.5}),
    }


def _serialize(msg: Any, msgtype: str) -> bytes:
    return bytes(m.TYPESTORE.serialize_cdr(msg, msgtype))


@pytest.mark.parametrize("msgtype", list(_messages()))
def test_conversion_to_rclpy_classes_and_back_is_lossless(msgtype: str) -> None:
    value = _messages()[msgtype]
    ros = to_ros(value, _resolve)
    assert type(ros).typename == msgtype  # type: ignore[attr-defined]
    assert _serialize(from_ros(ros, msgtype), msgtype) == _serialize(value, msgtype)


def test_byte_fields_become_one_byte_bytes() -> None:
    ros = to_ros(m.diagnostics_msg(0.0, m.ERROR, "", {}), _resolve)
    assert ros.status[0].level == b"\x02"
    assert from_ros(ros, "diagnostic_msgs/msg/DiagnosticArray").status[0].level == m.ERROR


def test_rclpy_modules_import_without_ros_only_where_they_must() -> None:
    importlib.import_module("gear_rig_sim.transport.ros_convert")
    if importlib.util.find_spec("rcl_interfaces") is None:
        with pytest.raises(ImportError):
            importlib.import_module("gear_rig_sim.transport.rclpy_backend")


MYPY_INI = """\
[mypy]
python_version = {py}
mypy_path = {stubs}
cache_dir = {cache}
disallow_untyped_defs = True
check_untyped_defs = True
warn_return_any = True
warn_unused_ignores = True
no_implicit_optional = True
[mypy-rclpy.*]
follow_imports = silent
[mypy-gear_rig_sim.params,gear_rig_sim.signals,gear_rig_sim.errors]
follow_imports = silent
[mypy-rcl_interfaces.*,rpyutils.*,rosidl_runtime_py.*,builtin_interfaces.*,unique_identifier_msgs.*,action_msgs.*,lifecycle_msgs.*,rosgraph_msgs.*,type_description_interfaces.*,service_msgs.*]
ignore_missing_imports = True
"""


def _mypy(tmp_path: Path, *targets: str) -> subprocess.CompletedProcess[str]:
    """mypy with rclpy's sources (copied from rclpy-intellisense, which lacks py.typed) on MYPYPATH."""
    spec = importlib.util.find_spec("rclpy")
    if spec is None or spec.origin is None:
        pytest.fail("rclpy-intellisense is a test dependency (setup.py extras 'test') but rclpy is not importable")
    stubs = tmp_path / "stubs"
    shutil.copytree(Path(spec.origin).parent, stubs / "rclpy", ignore=shutil.ignore_patterns("__pycache__"))
    ini = tmp_path / "mypy.ini"
    py = f"{sys.version_info.major}.{sys.version_info.minor}"
    ini.write_text(MYPY_INI.format(py=py, stubs=stubs, cache=tmp_path / "cache"), encoding="utf-8")
    return subprocess.run(
        [sys.executable, "-m", "mypy", "--config-file", str(ini), *targets],
        cwd=ROOT, capture_output=True, text=True, timeout=300, check=False,
    )


def test_rclpy_side_type_checks_against_rclpy_sources(tmp_path: Path) -> None:
    # mypy and rclpy-intellisense are test dependencies (setup.py extra "test"): no skipping.
    assert importlib.util.find_spec("mypy") is not None, "mypy is a test dependency"
    bad = tmp_path / "bad_call.py"
    bad.write_text(
        "from rclpy.node import Node\n\n\ndef f(node: Node) -> None:\n"
        "    node.create_timer(0.1, lambda: None, callback_groupp=None)\n",
        encoding="utf-8",
    )
    result = _mypy(
        tmp_path,
        "gear_rig_sim/transport/rclpy_backend.py",
        "gear_rig_sim/transport/ros_convert.py",
        str(bad),
    )
    lines = [line for line in result.stdout.splitlines() if ": error:" in line]
    ours = [line for line in lines if "bad_call.py" not in line]
    assert not ours, result.stdout
    # the negative control proves rclpy's signatures were really read (not taken as Any)
    assert any("callback_groupp" in line for line in lines), result.stdout
