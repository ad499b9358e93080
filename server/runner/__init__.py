"""The episode runner (one single-life trial as a task) and the manager of running episodes."""
