"""Co-simulation of a controller FMU with the pybullet PUMA 560 contour-following scene."""
