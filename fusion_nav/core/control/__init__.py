"""Local control: the robot model (eq. 6), the improved DWA (eq. 7-15), the fusion controller."""
