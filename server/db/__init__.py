"""Persistence: SQLAlchemy 2 async models, engine set-up, repository functions, frame files."""
