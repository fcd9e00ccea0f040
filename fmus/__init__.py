"""Controller FMUs (FMI 2.0 / 3.0 co-simulation) generated from design objects."""
