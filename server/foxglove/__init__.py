"""Foxglove: the topics, schemas and messages the MCAP export and the live view share, and the
live WebSocket view beside the service."""
