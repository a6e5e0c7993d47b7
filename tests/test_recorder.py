"""``wary record``'s library part (``controller/client/recorder.py``) without an arm: names and failures."""

from __future__ import annotations

import threading

import pytest
from wary.controller.base.errors import InputError
from wary.controller.client.processes import free_tcp_port, loopback
from wary.controller.client.recorder import ArmRecorder, next_free_name, record_demonstration


def test_the_next_free_name_skips_names_with_either_file(tmp_path):
    assert next_free_name(tmp_path) == "demo_001"
    (tmp_path / "demo_001.yaml").write_text("")
    (tmp_path / "demo_002.csv").write_text("")
    assert next_free_name(tmp_path) == "demo_003"


def test_no_arm_is_an_error_naming_the_key_and_nothing_is_written(tmp_path):
    stop = threading.Event()
    kwargs = dict(listen=[loopback(free_tcp_port())], arm="PSM2", namespace="lab", duration=1.0, stop=stop, dims=3,
                  plane_origin=None, rate=None, trim=True)
    with pytest.raises(InputError, match=r"^measured_cp: no measured_cp arrived on lab/PSM2/measured_cp within 0.2 s"):
        record_demonstration(tmp_path, "d", wait=0.2, **kwargs)
    stop.set()
    with pytest.raises(InputError, match=r"^measured_cp: interrupted before any measured_cp arrived"):
        record_demonstration(tmp_path, "d", wait=30.0, **kwargs)
    assert list(tmp_path.iterdir()) == []


def test_the_recorder_closes_its_session(tmp_path):
    with ArmRecorder(listen=[loopback(free_tcp_port())]) as recorder:
        assert recorder.cp_key == "PSM1/measured_cp" and len(recorder.recording) == 0
    assert recorder.session.is_closed()
