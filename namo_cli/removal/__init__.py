"""Removing one box (paper III-D): the plan and its execution, one executor per base.

:mod:`~namo_cli.removal.types` holds what every executor shares (the plan, the outcome,
the task-plan tail); :mod:`~namo_cli.removal.holonomic` plans and executes for the
holonomic base of the simple platform; :mod:`~namo_cli.removal.diffdrive_plan` and
:mod:`~namo_cli.removal.diffdrive` for the differential drive of the realistic one.
"""
