"""Everything that decides what the robot does next: skills, prompts, parsing, VLM clients,
planners. Nothing here knows about HTTP, the database or a particular robot."""
