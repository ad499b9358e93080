"""Unitree Go1 over high-level UDP: codec, UDP client, driver and the `Go1Robot` backend."""
