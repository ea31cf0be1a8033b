"""Global planning: adaptive A* (eq. 1-5), Douglas-Peucker, B-spline (eq. 16-17), metrics."""
