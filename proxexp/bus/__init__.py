"""The Dynamixel Protocol 2.0 bus: packets, the devices' control tables, calibration, budget.

The emulated devices that answer on it live with the worlds (``proxexp.world.emulated_bus``):
their plant is the PyBullet world.
"""
