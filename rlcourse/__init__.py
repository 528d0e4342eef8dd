"""What students get: the course's environments and the checks that test cells call.

This package never imports ``solutions``: it ships to students with the exercise notebooks.
Importing ``rlcourse`` registers the course environments with gymnasium (ids under
``rlcourse/``).
"""
from rlcourse import envs  # noqa: F401  (registers the environments)

__all__ = ["envs"]
