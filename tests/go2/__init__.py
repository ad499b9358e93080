"""Go2 IDL, emulator and SDK peer tests."""
