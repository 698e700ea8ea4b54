"""The pybullet world: bases, lidar, followers, the noise model.

pybullet prints a banner on the C-level stdout when it is imported; importing it here,
quietly, first keeps it (and any later engine output, see :mod:`namo_cli.quiet`) out of
the user's terminal. ``namo --verbose`` imports it loudly before anything else does.
"""

from namo_cli.quiet import import_pybullet_quietly

import_pybullet_quietly()
