"""Perception of what rides on the line: car bodies from the laser scans (pure numpy cores)."""
