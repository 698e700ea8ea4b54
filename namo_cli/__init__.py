"""namo: navigation among movable obstacles with total-time optimisation.

A reproduction of Zhang et al., "Navigation among movable obstacles using machine
learning based total time cost optimization", as a staged command-line pipeline.
"""

__version__ = "0.1.0"
