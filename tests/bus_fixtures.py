"""An emulated bus for tests: started per test, always stopped."""

from __future__ import annotations

import socket
from contextlib import contextmanager

import numpy as np

from proxexp.config import HandConfig, RealBackendConfig, SimBackendConfig, TaskConfig
from proxexp.hand import HandDescription
from proxexp.objects import CylinderConfig, shape_from_config
from proxexp.world.emulated_bus import EmulatedBus, Fault


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


@contextmanager
def emulated_bus(*faults: str, bus: RealBackendConfig | None = None, seed: int = 0):
    """An :class:`EmulatedBus` serving in a thread, stopped on exit whatever happens."""
    bus = bus or RealBackendConfig()
    bus.fiducial.udp_port = free_udp_port()
    emu = EmulatedBus(
        HandDescription.from_config(HandConfig()),
        shape_from_config(CylinderConfig()),
        TaskConfig(),
        bus,
        SimBackendConfig(),
        np.random.default_rng(seed),
        faults=tuple(Fault.parse(f) for f in faults),
    )
    emu.start()
    try:
        yield emu
    finally:
        emu.stop()
