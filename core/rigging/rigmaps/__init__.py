"""Bone-name patterns of rig families, as data (read by :mod:`core.bonemap`)."""
