"""Hardware in the loop: a Zenoh <-> CAN bridge and a simulated drive ECU.

- `codecs`: the CAN frame layouts packed with struct (fast path), `dbc`: the same layouts
  described in `afp_hil.dbc` and decoded with cantools;
- `bridge` (`cosim bridge BRIDGE.yaml`): a gateway between Zenoh key expressions and a CAN bus,
  routes from a bridge file, link health (heartbeats, gaps, stale data, CRC) and safe values;
- `ecu` (`cosim ecu-sim ECU.yaml`): a drive's dynamics and PID on the far side of the bus.

python-can, cantools and eclipse-zenoh are the `links` extra; import this package's modules
only where they are used.
"""
