"""frictionnet."""
