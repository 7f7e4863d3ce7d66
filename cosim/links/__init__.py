"""Links between partitions of one co-simulation (wire format, Zenoh transport)."""
