"""MCP for agents: one set of tools over stdio (`vlmpc mcp`) and streamable HTTP (`/mcp`)."""
