"""Benchmarks behind `bb-usd bench ...`: medians of repeated runs, each against a baseline in the
same run, never asserted in tests. A module per family: `model` (generate, sample), `geometry`
(pcg, rebuild), `render`, `city` (city-open, ray-tasks)."""

DEFAULT_PROMPT = "a three-storey red brick townhouse with a gable roof and two balconies"
