"""Experiments: many episodes or removals run in parallel, resumably.

:mod:`~namo_cli.experiments.pool` is the one process pool every parallel stage uses;
:mod:`~namo_cli.experiments.benchmark` runs benchmark episodes (rows of
``episodes.parquet``); :mod:`~namo_cli.experiments.removal_samples` runs the
removal-time samples (rows of the cost dataset) through the platforms' removal executors.
"""
