"""Camera tests."""
