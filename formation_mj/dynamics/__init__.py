"""The vessel model (1a)-(1b), the disturbances and the ocean current: pure functions and frozen parameters."""
