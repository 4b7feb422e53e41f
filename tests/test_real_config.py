"""Config of the real hand: hand=lab, what each modality needs, the tracker stream, emulate."""

import dataclasses
import json
import socket
import time

import pytest
import yaml
from bus_fixtures import free_udp_port
from cli_fixtures import compose_config
from hydra.errors import ConfigCompositionException
from typer.testing import CliRunner

from proxexp.cli import CONF_DIR, app
from proxexp.config import HandConfig, TrackerStreamConfig
from proxexp.hand import HandDescription
from proxexp.validation import validate
from proxexp.world.real import TrackerStream


def test_the_lab_hand_sets_every_key_itself_and_validates_on_the_real_backend():
    lab = yaml.safe_load((CONF_DIR / "hand" / "lab.yaml").read_text())
    keys = {f.name for f in dataclasses.fields(HandConfig)}
    assert keys - set(lab) == set(), "the lab hand must not inherit the simulation's defaults"
    validate(compose_config("hand=lab", "backend=real"))


def test_the_real_backends_filter_casts_the_hands_beam_and_has_no_cone_of_its_own():
    import numpy as np

    from proxexp.trial.build import Components

    cfg = compose_config("hand=lab", "backend=real", "modality=proximity", "hand.tof.cone_rays=7")
    validate(cfg)
    pf = Components.from_config(cfg).make_estimator(np.random.default_rng(0))._pf
    assert pf.cone_rays == 7
    assert pf.cone_half_angle == pytest.approx(np.radians(cfg.hand.tof.cone_half_angle_deg))
    # The beam is the sensor's: the real backend keeps no second copy of it.
    with pytest.raises(ConfigCompositionException, match="backend.tof"):
        compose_config("backend=real", "backend.tof.cone_rays=7")


@pytest.mark.parametrize(("backend", "sigma_mm"), [("sim", 2.0), ("real", 3.0)])
def test_the_fiducial_filter_takes_its_noise_from_either_backends_tracker(backend, sigma_mm):
    import numpy as np

    from proxexp.trial.build import Components

    cfg = compose_config(
        f"backend={backend}", "modality=fiducial", f"backend.fiducial.sigma_mm={sigma_mm}"
    )
    kf = Components.from_config(cfg).make_estimator(np.random.default_rng(0))._kf
    np.testing.assert_allclose(kf._R, np.eye(2) * (sigma_mm * 1e-3) ** 2)


def _is_at(stream: TrackerStream, x: float) -> bool:
    pose, _ = stream.latest()
    return pose is not None and pose[0] == x


def test_tracker_stream_keeps_the_newest_pose_and_counts_bad_lines():
    port = free_udp_port()
    hand = HandDescription.from_config(HandConfig())
    stream = TrackerStream(TrackerStreamConfig(udp_port=port), hand)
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
    result = runner.invoke(app, ["emulate", "hand=lab", "backend.baud_rate=57600"])
    assert result.exit_code == 2 and "backend.baud_rate: one tick needs" in result.output


def test_the_real_backend_refuses_a_hand_that_exists_in_simulation_only():
    """The default hand (hand=opposed) is a simulated design: the physical hand is never
    driven with its geometry; the refusal names the hand to pass."""
    from proxexp.validation import ConfigError

    with pytest.raises(ConfigError, match="hand=opposed exists in simulation only.*hand=lab"):
        validate(compose_config("backend=real"))
    validate(compose_config("hand=lab", "backend=real"))
