"""Robot backends (MuJoCo sim, Unitree Go1 over UDP, a Go1 emulator) and cameras.

Everything here implements the narrow `Robot` and `Camera` seams; nothing here knows about
planners or HTTP.
"""
