"""The realistic tier (paper IV-B; issue #7): the Gazebo + Jackal conditions in pybullet.

The paper's realistic runs use Gazebo with a Clearpath Jackal, sensor noise and action
uncertainty; its conclusion names what broke there (localisation error causing
collisions and failed loads, the carried box falling off) and leaves recovery as future
work. This package reproduces those conditions in the simple tier's world and recovers
from them:

* :mod:`~namo_cli.realistic.diffdrive`: the Jackal-sized differential-drive base (why a
  kinematic model on the joint base rather than pybullet's Husky is said there), its
  world, the contact log; :func:`~namo_cli.realistic.diffdrive.realistic_params`.
* :mod:`~namo_cli.realistic.noise`: every noise source (each a parameter of
  ``params.realistic``, 0 = off) and :class:`~namo_cli.realistic.noise.Perception`, the
  estimated state the robot acts on.
* :mod:`~namo_cli.realistic.drive`: path, turn and pull followers on the estimate.
* :mod:`~namo_cli.realistic.planning`: grasp candidates, local approach, the
  non-holonomic pull that leaves the robot a way out.
* :mod:`~namo_cli.realistic.removal`: docking, retried loads, slips;
  :func:`~namo_cli.realistic.removal.run_realistic_removal` for the cost dataset.
* :mod:`~namo_cli.realistic.episode`: the episode loop with recovery
  (``run_episode(..., tier="realistic")`` lands there).
* :mod:`~namo_cli.realistic.bench`: benchmark rows and the notes under Table III.
"""
