"""Evaluation tooling: Table-1 sweeps in simulation, reports, plots, cost, replay and export.

Parts, each one job: `plan` (what a sweep runs, its trials and the manifest that makes it
resumable), `runtime` (one process's episode runner, shared by local workers and Ray tasks),
`local` and `ray_pool` (where the trials run), `progress` (the Rich bar), `results` (sweep
episodes read back from the database), `report` (Table-1 tables as Markdown, CSV and JSON),
`paper` (the paper's own figures), `plots`, `cost`, `document` (the versioned results.json)
with `machine` (the machine it records), `verify`, `rerun` and `verify_view` (re-running a
results file's trials on this machine and comparing them), `replay` (counterfactual re-asks
of a logged episode) and `export` (JSON lines or MP4 of an episode). Episodes a sweep runs are
ordinary episodes in the database; the sweep's out folder only remembers which ones are its.
"""
