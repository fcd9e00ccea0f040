"""The pybullet world: PUMA 560, roller tool on a wrist F/T sensor, workpieces, sensors."""
