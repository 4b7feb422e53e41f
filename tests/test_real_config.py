"""Config of the real hand: hand=lab, what each modality needs, the tracker stream, emulate."""

import dataclasses
import json
import socket
import time

import pytest
import yaml
from bus_fixtures import free_udp_port
from hydra import compose, initialize_config_dir
from omegaconf import open_dict
from typer.testing import CliRunner

from proxexp.cli import CONF_DIR, app
from proxexp.config import HandConfig
from proxexp.validation import ConfigError, validate
from proxexp.world.real import TrackerStream


def compose_cfg(*overrides):
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose("config", overrides=list(overrides))


def test_the_lab_hand_sets_every_key_itself_and_validates_on_the_real_backend():
    lab = yaml.safe_load((CONF_DIR / "hand" / "lab.yaml").read_text())
    keys = {f.name for f in dataclasses.fields(HandConfig)}
    assert keys - set(lab) == set(), "the lab hand must not inherit the simulation's defaults"
    validate(compose_cfg("hand=lab", "backend=real"))


def test_a_filter_with_a_cone_on_a_backend_without_one_is_refused():
    cfg = compose_cfg("backend=real", "modality=proximity")
    with open_dict(cfg):
        del cfg.backend.tof
    with pytest.raises(ConfigError, match="filter.expected_model: cone needs the ToF beam"):
        validate(cfg)
    cfg.filter.expected_model = "line"
    validate(cfg)


def test_the_fiducial_modality_on_a_backend_without_a_tracker_is_refused():
    cfg = compose_cfg("backend=real", "modality=fiducial")
    with open_dict(cfg):
        del cfg.backend.fiducial
    with pytest.raises(ConfigError, match="modality: fiducial needs a fiducial tracker"):
        validate(cfg)


def _is_at(stream: TrackerStream, x: float) -> bool:
    pose, _ = stream.latest()
    return pose is not None and pose[0] == x


def test_tracker_stream_keeps_the_newest_pose_and_counts_bad_lines():
    port = free_udp_port()
    stream = TrackerStream(port)
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            good = json.dumps({"t": 1.0, "x_m": -0.04, "y_m": 0.05})
            newer = json.dumps({"t": 2.0, "x_m": 0.01, "y_m": 0.06})
            sock.sendto(f'{good}\nnot json\n{{"x_m": 1}}\n{newer}\n'.encode(), ("127.0.0.1", port))
            deadline = time.perf_counter() + 3
            # One datagram, read line by line: wait for its last line.
            while not _is_at(stream, 0.01) and time.perf_counter() < deadline:
                time.sleep(0.01)
        pose, arrival = stream.latest()
        assert pose.tolist() == [0.01, 0.06] and arrival <= time.perf_counter()
        assert stream.bad_lines == 2
    finally:
        stream.close()


def test_emulate_refuses_a_bad_fault_or_override_with_exit_2():
    runner = CliRunner()
    result = runner.invoke(app, ["emulate", "--fault", "dorp:11"])
    assert result.exit_code == 2 and "unknown kind 'dorp'" in result.output
    result = runner.invoke(app, ["emulate", "backend.baud_rate=57600"])
    assert result.exit_code == 2 and "backend.baud_rate: one tick needs" in result.output
