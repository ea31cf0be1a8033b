"""Maps: the occupancy grid model, Nav2 map_server I/O and MovingAI benchmarks."""
