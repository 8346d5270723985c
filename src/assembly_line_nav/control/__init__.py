"""Twist to wheels: eq. 1, Algorithm 1, the steering loop, limits, path following."""
