"""What every part shares: the robot description, the line world, config reading."""
