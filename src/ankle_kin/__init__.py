"""ankle-kin: alignment-free joint angles in a virtual reference frame (Pontius & Kim 2021)."""

__version__ = "0.1.0"
