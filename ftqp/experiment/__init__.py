"""Run configs, runs, records, output folders and verdicts."""
