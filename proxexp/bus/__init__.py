"""The Dynamixel Protocol 2.0 bus: packets, the devices' control tables and an emulated bus."""
