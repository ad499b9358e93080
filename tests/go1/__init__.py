"""Go1 codec, driver and emulator tests."""
