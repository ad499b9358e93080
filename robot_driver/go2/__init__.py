"""Unitree Go2 over DDS (Cyclone DDS): the IDL types of its sport and state topics, and the Go2
emulator on loopback."""
