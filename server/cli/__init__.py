"""The `vlmpc` command line; `main.app` is the console entry point."""
