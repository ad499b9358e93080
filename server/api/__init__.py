"""The HTTP face of the service: REST, WebSocket, metrics and the dashboard's static files."""
