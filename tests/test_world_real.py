"""backend=real against the emulated bus: connection errors, limits, torque off, faults."""

import signal
import subprocess
import sys
import termios
import threading
import time

import numpy as np
import pandas as pd
import pytest
from bus_fixtures import emulated_bus
from cli_fixtures import compose_config, proxexp_process

from proxexp.analysis import analyze
from proxexp.bus.calibration import Calibration
from proxexp.config import BusCalibrationConfig, HandConfig, RealBackendConfig, TaskConfig
from proxexp.hand import HandDescription
from proxexp.trial.build import Components
from proxexp.trial.runner import run_experiment
from proxexp.trial.trial import run_trial
from proxexp.world import Action, WorldFault
from proxexp.world.emulated_bus import Fault
from proxexp.world.real import BusError, PortLost, RealWorld

HAND = HandDescription.from_config(HandConfig())
# Short trials: the approach takes about 1.4 s of wall clock, control this long after it. The
# physical hand's description, as every command for it takes (the emulated plant's values).
SHORT = [
    "hand=lab",
    "task.timeout_s=0.5",
    "backend.placement_hold_s=0.1",
    "backend.placement_timeout_s=10",
]
# Packets into the second trial when the emulated adapter is pulled: about 30 to open the
# bus and place the object, then 5 per 30 Hz tick, so some 20 ticks into its approach.
UNPLUG_INTO_TRIAL = 150


def real_cfg(emu, *overrides):
    return compose_config(
        "backend=real",
        f"backend.port={emu.port}",
        f"backend.fiducial.udp_port={emu.bus.fiducial.udp_port}",
        *SHORT,
        *overrides,
    )


def backend_of(emu, **changes) -> RealBackendConfig:
    cfg = RealBackendConfig(port=emu.port)
    cfg.fiducial.udp_port = emu.bus.fiducial.udp_port
    for key, value in changes.items():
        setattr(cfg, key, value)
    return cfg


def wait_for(condition, timeout_s: float = 60.0) -> bool:
    deadline = time.perf_counter() + timeout_s
    while not condition():
        if time.perf_counter() > deadline:
            return False
        time.sleep(0.01)
    return True


def torque_values(emu, motor_id):
    return [e["value"] for e in emu.events if e["event"] == "torque" and e["id"] == motor_id]


def torque_is_off(emu, timeout_s: float = 3.0) -> bool:
    """Whether every motor's last torque command was off (the emulator may still be working
    through writes queued behind a slow reply: wait for it)."""
    deadline = time.perf_counter() + timeout_s
    while True:
        if all(torque_values(emu, m)[-1:] == [0] for m in emu.bus.ids.motors):
            return True
        if time.perf_counter() > deadline:
            return False
        time.sleep(0.05)


def test_a_missing_port_fails_fast_naming_it():
    cfg = RealBackendConfig(port="/dev/ttyNOSUCHPORT")
    t0 = time.perf_counter()
    with pytest.raises(BusError, match="port /dev/ttyNOSUCHPORT does not exist.*proxexp emulate"):
        RealWorld(HAND, TaskConfig(), cfg)
    assert time.perf_counter() - t0 < 5.0


def test_cli_with_a_missing_port_exits_2_with_the_message(tmp_path):
    result = subprocess.run(
        [sys.executable, "-m", "proxexp.cli", "run", "backend=real", "hand=lab",
         "backend.port=/dev/ttyNOPE", "trials=1", f"hydra.run.dir={tmp_path / 'run'}"],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert result.returncode == 2
    assert "port /dev/ttyNOPE does not exist" in result.stderr
    assert "Traceback" not in result.stderr


def test_a_busy_port_is_refused_while_another_world_holds_it():
    with emulated_bus() as emu:
        first = RealWorld(HAND, TaskConfig(), backend_of(emu))
        try:
            with pytest.raises(BusError, match=f"port {emu.port} is busy"):
                RealWorld(HAND, TaskConfig(), backend_of(emu))
        finally:
            first.close()


def test_a_wrong_model_number_or_a_silent_id_names_the_device():
    with emulated_bus() as emu:
        cfg = backend_of(emu)
        cfg.ids.encoders, cfg.ids.brakes = 31, 21  # swapped: 31 is the brake driver
        with pytest.raises(BusError, match="ID 31 .* is model 21507; .* the encoder board"):
            RealWorld(HAND, TaskConfig(), cfg)
        cfg = backend_of(emu)
        cfg.ids.encoders = 40
        with pytest.raises(BusError, match=r"encoder board \(ID 40\) .* does not answer a ping"):
            RealWorld(HAND, TaskConfig(), cfg)


def test_a_command_beyond_a_limit_is_refused_and_never_sent():
    with emulated_bus() as emu:
        world = RealWorld(HAND, TaskConfig(), backend_of(emu))
        try:
            obs = world.reset()
            sent = emu.devices[1].get("goal_position")
            with pytest.raises(WorldFault, match=r"left motor \(ID 1\).*7.000 rad.*not sent"):
                world.step(Action(np.array([7.0, 0.0]), np.ones(6, dtype=bool)))
            # Below the range too: a motor turned back past its zero slackens the tendon.
            lo = HAND.actuation.motor_min
            with pytest.raises(WorldFault, match=rf"right motor \(ID 2\).*{lo - 0.5:.3f} rad"):
                world.step(Action(np.array([0.0, lo - 0.5]), np.ones(6, dtype=bool)))
            time.sleep(0.1)
            assert emu.devices[1].get("goal_position") == sent
            assert emu.devices[2].get("goal_position") == emu.calibration.motor_ticks([0, 0])[1]
            # A finger already past its joint limit may relax but not be pulled further.
            bent = obs.joint_angles.copy()
            bent[1] = np.radians(HandConfig().joint_max_deg + 10.0)
            pull = Action(obs.motor_positions + 0.1, np.ones(6, dtype=bool))
            with pytest.raises(WorldFault, match="joint 1 at 100.0 deg is past its limit"):
                world.check_command(pull, bent, obs.motor_positions)
            world.check_command(Action(obs.motor_positions, pull.brakes), bent, obs.motor_positions)
        finally:
            world.close()
        assert torque_is_off(emu)


def test_calibration_maps_counts_to_angles_and_back_with_offsets_and_directions():
    cal = Calibration(
        BusCalibrationConfig(
            motor_zero_ticks=[4000, 100],
            motor_directions=[-1, 1],
            encoder_zero_ticks=[4090, 10, 2048, 0, 0, 0],
            encoder_directions=[1, -1, 1, 1, 1, 1],
        )
    )
    q = np.radians([10.0, 45.0, 89.0, 0.0, 30.0, 60.0])
    assert np.allclose(cal.joint_rad(cal.joint_raw(q)), q, atol=np.pi / 4096)
    assert cal.joint_raw(q)[0] == (4090 + round(10 / 360 * 4096)) % 4096  # wraps past 4095
    motors = np.array([3.0, 5.5])
    assert cal.motor_ticks(motors)[0] == 4000 - round(3.0 / (2 * np.pi) * 4096)
    assert np.allclose(cal.motor_rad(cal.motor_ticks(motors)), motors, atol=2 * np.pi / 4096)


@pytest.mark.parametrize("exit_path", [RuntimeError, KeyboardInterrupt])
def test_an_exception_or_ctrl_c_mid_trial_turns_torque_off(exit_path):
    with emulated_bus() as emu:
        parts = Components.from_config(real_cfg(emu, "modality=fiducial"))
        ticks = []

        def interrupt(obs):
            ticks.append(obs.t)
            if len(ticks) == 10:
                raise exit_path("stop here")

        with pytest.raises(exit_path, match="stop here"):
            run_trial(parts, 0, 0, on_tick=interrupt)
        assert torque_values(emu, 1)[-2:] == [1, 0] and torque_is_off(emu)


def test_sigterm_mid_run_turns_torque_off_and_ends_by_sigterm(tmp_path):
    with emulated_bus() as emu:
        udp = emu.bus.fiducial.udp_port
        cmd = [
            sys.executable,
            "-m",
            "proxexp.cli",
            "run",
            "backend=real",
            f"backend.port={emu.port}",
            f"backend.fiducial.udp_port={udp}",
            "modality=fiducial",
            "trials=1",
            *SHORT,
        ]
        cmd.append(f"hydra.run.dir={tmp_path / 'run'}")
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        try:
            deadline = time.perf_counter() + 60
            while not torque_values(emu, 1)[-1:] == [1] and time.perf_counter() < deadline:
                time.sleep(0.05)
            assert torque_values(emu, 1)[-1:] == [1], "the run never turned torque on"
            proc.send_signal(signal.SIGTERM)
            proc.wait(timeout=30)
        finally:
            if proc.poll() is None:
                proc.kill()
        # Killed by SIGTERM, as the simulation is: a shell's status 143, not Ctrl-C's 130.
        assert proc.returncode == -signal.SIGTERM, proc.stderr.read().decode()[-2000:]
        assert torque_is_off(emu)


def run_dir_of(tmp_path, emu, *overrides):
    cfg = real_cfg(emu, "trials=1", "modality=fiducial", *overrides)
    run_experiment(cfg, tmp_path / "run")
    trial = tmp_path / "run" / "trials" / "trial_0000"
    return pd.read_csv(tmp_path / "run" / "trials.csv"), trial


# Each fault, when it starts, and what the user sees in trials.csv and fault.txt.
FAULTS = [
    ("silent:11:after=40", "left fingertip board (ID 11): no reply (timeout) (3 attempts)"),
    ("drop:12:after=40", "right fingertip board (ID 12): no reply (timeout)"),
    ("crc:21:after=20", "encoder board (ID 21): corrupt reply (bad CRC or garbled bytes)"),
    ("latency:1:after=30:ms=100", "left motor (ID 1): no reply (timeout)"),
    ("hardware_error:2:after=30", "right motor (ID 2): hardware error status 0x20 (overload)"),
    ("tracker_silent:after=20", "tracker: no pose on UDP port"),
    ("stale:12:after=40", "right fingertip board (ID 12): readings stale: sequence counter stuck"),
]


@pytest.mark.parametrize("fault,message", FAULTS)
def test_each_fault_past_its_retries_aborts_the_trial_keeping_its_data(tmp_path, fault, message):
    with emulated_bus(fault) as emu:
        table, trial = run_dir_of(tmp_path, emu)
        assert torque_is_off(emu)
    assert table["status"].tolist() == ["aborted"]
    assert (trial / "fault.txt").read_text().startswith(message)
    steps = pd.read_csv(trial / "steps.csv")
    assert len(steps) >= 5 and steps["q0_deg"].notna().all()


def test_a_garbled_board_aborts_with_its_name(tmp_path):
    with emulated_bus("garble:11:after=40") as emu:
        table, trial = run_dir_of(tmp_path, emu)
    assert table["status"].tolist() == ["aborted"]
    assert (trial / "fault.txt").read_text().startswith("left fingertip board (ID 11): ")


# Two lost replies in a row, each within the three attempts: a fingertip board's read, the
# brake driver's write (every tick writes the brakes).
@pytest.mark.parametrize(
    "fault",
    ["drop:11:after=40:count=2", "drop:31:after=40:count=2", "latency:1:after=30:ms=5:count=5"],
)
def test_a_fault_within_the_retries_leaves_the_trial_whole(tmp_path, fault):
    with emulated_bus(fault) as emu:
        table, trial = run_dir_of(tmp_path, emu)
    assert table["status"].tolist() == ["ok"]
    assert not (trial / "fault.txt").exists()


def test_trial_abort_stop_ends_the_run_after_the_aborted_trial(tmp_path):
    with emulated_bus("silent:11:after=40") as emu:
        cfg = real_cfg(emu, "trials=2", "modality=fiducial", "trial_abort=stop")
        table = run_experiment(cfg, tmp_path / "run")
    assert table["status"].tolist() == ["aborted"]


def test_trial_abort_next_goes_on_and_analyze_leaves_the_aborted_trial_out(tmp_path):
    # Four lost replies: three end trial 0, the fourth is retried away at trial 1's ping.
    with emulated_bus("drop:11:after=40:count=4") as emu:
        cfg = real_cfg(emu, "trials=2", "modality=fiducial", "trial_abort=next")
        table = run_experiment(cfg, tmp_path / "run")
    assert table["status"].tolist() == ["aborted", "ok"]
    result = analyze([tmp_path / "run"], out_dir=tmp_path / "analysis")
    assert any("trial 0 has status 'aborted'; left out" in str(p) for p in result.problems)
    row = pd.read_csv(tmp_path / "analysis" / "table1.csv").iloc[0]
    assert row["n_trials"] == 1


def test_placement_by_prompt_asks_the_operator_with_the_start():
    with emulated_bus() as emu:
        asked = []
        world = RealWorld(HAND, TaskConfig(), backend_of(emu, placement="prompt"), asked.append)
        try:
            world.reset()
        finally:
            world.close()
    assert asked == ["Place the object at x = -45 mm, y = 45 mm and press Enter "]


def test_an_object_never_seen_at_the_start_aborts_the_trial_naming_the_tracker(tmp_path):
    with emulated_bus() as emu:  # its object stands at the paper's start, (-45, 45) mm
        table, trial = run_dir_of(
            tmp_path, emu, "task.start_mm=[-30,45]", "backend.placement_timeout_s=1"
        )
    assert table["status"].tolist() == ["aborted"]
    assert (
        (trial / "fault.txt")
        .read_text()
        .startswith("tracker: the object was not seen within 3.0 mm of the start (-30, 45) mm")
    )


def test_a_device_that_fails_while_configuring_stops_the_run_naming_it():
    # The brake driver answers its ping, then nothing: the first brake write cannot go.
    with emulated_bus("silent:31:after=1") as emu:
        with pytest.raises(BusError, match=r"brake driver \(ID 31\): no reply .* configuring"):
            RealWorld(HAND, TaskConfig(), backend_of(emu))


def test_a_port_error_is_retried_then_ends_the_trial_naming_the_port():
    with emulated_bus() as emu:
        world = RealWorld(HAND, TaskConfig(), backend_of(emu))
        try:
            world.reset()
            write = world._ph.writeTxRx
            raised = []

            def fails(times):
                def write_or_raise(*args):
                    if len(raised) < times:
                        raised.append(1)
                        raise termios.error(5, "Input/output error")
                    return write(*args)

                return write_or_raise

            world._ph.writeTxRx = fails(2)  # two of the three attempts: a retry gets through
            world.step(Action(np.zeros(2), np.ones(6, dtype=bool)))
            raised.clear()
            world._ph.writeTxRx = fails(3)
            with pytest.raises(
                PortLost,
                match=rf"port {emu.port}: lost \(termios.error: \(5, 'Input/output error'\)\) "
                r"writing brakes to the brake driver \(ID 31\) \(3 attempts\)",
            ):
                world.step(Action(np.zeros(2), np.ones(6, dtype=bool)))
        finally:
            world.close()  # must not raise on the dead port


def test_an_unplugged_adapter_ends_the_run_keeping_both_trials_and_exits_3(tmp_path):
    with emulated_bus() as emu:
        # A trial's length in packets follows the wall clock, so the fault is set once the
        # first trial is over (the plant re-placed after it), to land inside the second.
        def unplug_in_trial_1():
            if wait_for(lambda: sum(e["event"] == "plant_reset" for e in emu.events) >= 2):
                after = emu.bus_packets + UNPLUG_INTO_TRIAL
                emu.faults = (Fault.parse(f"unplug:after={after}"),)

        threading.Thread(target=unplug_in_trial_1, daemon=True).start()
        port = emu.port
        result = proxexp_process(
            "run", "backend=real", f"backend.port={port}",
            f"backend.fiducial.udp_port={emu.bus.fiducial.udp_port}", "modality=proximity",
            "trials=2", "trial_abort=next", *SHORT, f"hydra.run.dir={tmp_path / 'run'}",
            timeout=180,
        )  # fmt: skip
        assert any(e["event"] == "unplug" for e in emu.events)
    assert result.returncode == 3, result.stderr
    assert "Traceback" not in result.stderr
    assert f"proxexp run: error: port {port} lost in trial 1: the run ends here" in result.stderr
    table = pd.read_csv(tmp_path / "run" / "trials.csv")
    assert table["status"].tolist() == ["ok", "aborted"]
    trial = tmp_path / "run" / "trials" / "trial_0001"
    assert (trial / "fault.txt").read_text().startswith(f"port {port}: lost (")
    steps = pd.read_csv(trial / "steps.csv")
    assert len(steps) >= 5 and steps["q0_deg"].notna().all()


def test_an_emulated_unplug_closes_the_port_after_its_packets_and_close_does_not_raise():
    # Opening the bus takes 19 packets: 6 pings, 12 settings, the brakes.
    with emulated_bus("unplug:after=19") as emu:
        world = RealWorld(HAND, TaskConfig(), backend_of(emu))
        try:
            with pytest.raises(
                PortLost, match=rf"^port {emu.port}: lost \(.*\) writing torque_enable to the left"
            ):
                world.reset()
        finally:
            world.close()
        assert [e["packets"] for e in emu.events if e["event"] == "unplug"] == [20]
