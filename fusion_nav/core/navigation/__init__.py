"""Navigation: the obstacle layer and the navigator between "a goal arrived" and its outcome."""
