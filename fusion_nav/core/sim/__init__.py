"""Simulation: the world, the lidar, the simulated base, seeded scenarios and runs."""
