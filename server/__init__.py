"""The vlmpc service: episode runner, event bus, REST + WebSocket API, persistence, CLI."""
