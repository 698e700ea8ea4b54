"""Platforms: what a tier is (a robot, its world, its sensing, its removal executor).

:class:`~namo_cli.platforms.base.Platform` is the contract the one episode loop
(:mod:`namo_cli.episode`) runs on; :mod:`~namo_cli.platforms.simple` (holonomic base,
exact sensing) and :mod:`~namo_cli.platforms.realistic` (differential drive, noise,
slips) implement it, and :mod:`~namo_cli.platforms.tiers` registers each as a tier.
"""
