# The physical hand over a Dynamixel Protocol 2.0 bus (docs/hardware.md). Rehearse without
# hardware: `proxexp emulate` prints a port; run with backend.port=THAT_PORT.
defaults:
  - real_schema
  - _self_
name: real
